"""A policy written in Python, run by the library's search loop (``fusebot.sim.run_episode``
and ``fusebot.sim.run_trial``) exactly where a built-in policy would be."""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple, Union

Choice = Union[None, int, Tuple[Optional[int], str]]


class Policy:
    """Subclass and implement :meth:`choose`.

    At every decision the search loop calls ``choose(observation)`` with what the robot sees,
    never the simulator's ground truth. ``observation`` is a dict:

    - ``depth``: float32 ``(h, w)``, metres (0: no reading); ``color``: uint8 ``(h, w, 3)`` RGB
      or None; ``K``: 3 x 3 intrinsics (pixels); ``T_world_camera``: 4 x 4 (camera frame,
      OpenCV axes, to world frame, metres).
    - ``labels``: uint16 ``(h, w)`` instance masks (0: background).
    - ``masks``: one dict per mask: ``label``, ``pixels``, ``grasp_quality`` (g_i of eq. 2, in
      [0, 1]), ``feasible`` (the planned top-down grasp's jaws descend clear), ``target_pixels``
      (target-coloured pixels in it), ``blockers`` (labels of masks on it or under its jaws,
      nearest first), ``centroid_world_xy`` (metres), ``score_eq1`` (the paper's eq. 1 score
      from the occupancy distribution, or None).
    - ``target_in_sight`` (bool) and ``target_mask`` (its label, or None).
    - ``grid``: the workspace grid (``min``, ``max``, ``resolution`` in metres, ``shape``);
      ``visibility``: uint8 ``(nx, ny, nz)`` (0 unobserved, 1 free, 2 surface);
      ``distribution``: float32 ``(nx, ny, nz)`` summing to 1, or None when it cannot be formed.
    - ``tags``: the localized tags (``fusebot.Tag``, world frame, metres); ``catalog``:
      ``{epc: (a, b, c)}`` box sides in metres; ``target``: ``{"dims_m", "epc"}``.
    - ``frames``: frames integrated into the map so far.

    ``choose`` returns the label of the mask to grasp (the library plans the grasp on it: jaws
    centred on the mask, closing across its narrow side, straight down), None to stop, or
    ``(label or None, reason)``; the reason goes into the step log.

    ``name`` names the policy in logs and results (default: the class name); ``uses_scan``
    says whether the square scan's time is charged to it (default True).
    """

    name: Optional[str] = None
    uses_scan: bool = True

    def choose(self, observation: Dict[str, Any]) -> Choice:
        raise NotImplementedError("a fusebot.Policy implements choose(observation)")
