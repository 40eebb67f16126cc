"""fusebot: RF-Visual mechanical search (FuseBot, RSS 2022) from Python.

numpy in, numpy out; the library (Rust) computes with the GIL released.

Frames and units everywhere: metres and radians. The world frame is right-handed, z up, the
table top at z = 0. ``T_world_camera`` (float64 ``(4, 4)``) maps points in the camera frame
(OpenCV axes: x right, y down, z forward) to the world frame. ``K`` (float64 ``(3, 3)``) is
the pinhole intrinsics in pixels. Depth images are float32 ``(h, w)`` in metres along the
optical axis, 0 (or NaN) where there is no reading. Grids are C-ordered ``(nx, ny, nz)``;
voxel ``(i, j, k)`` is centred at ``min + (i + 1/2, j + 1/2, k + 1/2) * resolution``.

Bad input raises :class:`FusebotError` (a ``ValueError``) with the message the ``fusebot``
command prints: the file, the field and the value.
"""

from __future__ import annotations

import warnings as _warnings
from typing import Any, List, Mapping, Optional, Union

from . import _fusebot
from ._fusebot import (
    FusebotError,
    Scan,
    Tag,
    VisibilityMap,
    __version__,
    distribution,
    example_bag,
    grasp_maps,
    load_scan,
    plan,
    segment,
)
from .policy import Policy
from . import sim

__all__ = [
    "FusebotError",
    "Policy",
    "Scan",
    "Tag",
    "VisibilityMap",
    "__version__",
    "antenna_box",
    "distribution",
    "example_bag",
    "grasp_maps",
    "load_scan",
    "localize",
    "plan",
    "reads_columns",
    "segment",
    "sim",
]


def reads_columns(reads: Any) -> dict:
    """The columns of ``reads``: a numpy structured array (field names as ``rfid.csv``'s
    columns), a pandas DataFrame, or a mapping of column name to sequence, as a dict."""
    names = getattr(getattr(reads, "dtype", None), "names", None)
    if names:
        return {n: reads[n].tolist() for n in names}
    if hasattr(reads, "columns") and hasattr(reads, "to_numpy"):  # a pandas DataFrame
        return {str(c): reads[c].to_numpy().tolist() for c in reads.columns}
    if isinstance(reads, Mapping):
        return {
            str(k): (v.tolist() if hasattr(v, "tolist") else list(v)) for k, v in reads.items()
        }
    raise FusebotError(
        "reads: expected a numpy structured array, a pandas DataFrame or a dict of columns"
    )


#: The box :func:`localize` searches when no workspace is given: this far (metres) beside the
#: antenna's positions, from just below the table top (z = 0) up to the lowest antenna position,
#: in cells of this size.
DEFAULT_SEARCH_MARGIN_M = 0.5
DEFAULT_SEARCH_RESOLUTION_M = 0.025


def antenna_box(columns: Mapping[str, Any]) -> tuple:
    """The ``(min, max, resolution)`` box (world frame, metres) that :func:`localize` searches
    when it is given no workspace: the antenna's positions grown by
    ``DEFAULT_SEARCH_MARGIN_M`` horizontally, from 5 cm below the table top (z = 0) to the
    lowest antenna position (the antenna looks down on the pile)."""
    try:
        xyz = [[float(v) for v in columns[c]] for c in ("antenna_x", "antenna_y", "antenna_z")]
    except KeyError as e:
        raise FusebotError(f"reads: no column {e.args[0]}") from None
    except (TypeError, ValueError) as e:
        raise FusebotError(f"reads: antenna position: {e}") from None
    finite = [[v for v in c if v == v and abs(v) != float("inf")] for c in xyz]
    if not all(finite):
        raise FusebotError("reads: no row with a finite antenna position")
    m = DEFAULT_SEARCH_MARGIN_M
    top = min(finite[2])
    if not top > 0.0:
        raise FusebotError(
            f"reads: the lowest antenna_z is {top} m: the antenna must be above the table "
            "(z = 0); give the workspace"
        )
    lo = (min(finite[0]) - m, min(finite[1]) - m, -0.05)
    hi = (max(finite[0]) + m, max(finite[1]) + m, top)
    return (lo, hi, DEFAULT_SEARCH_RESOLUTION_M)


def localize(
    reads: Any,
    workspace: Optional[Union[VisibilityMap, Scan, tuple]] = None,
    warn: bool = True,
) -> List[Tag]:
    """Localizes every tag of ``reads`` (RFID reads), as ``fusebot localize`` does.

    ``reads``: a numpy structured array, a pandas DataFrame or a dict of columns named as
    ``rfid.csv``'s: ``epc``; ``antenna_x``, ``antenna_y``, ``antenna_z`` (the antenna's phase
    centre, world frame, metres); and ``range_m`` (metres) or ``phase_rad`` (radians) with
    ``frequency_hz`` (hertz); optionally ``rssi_dbm`` and ``timestamp_s``. NaN or None leaves a
    cell empty (a row with no ``range_m`` is a phase read). The reads are checked by the same
    reader as ``rfid.csv``: an error names the column and ``line N``, which is row ``N - 2``
    (counting rows from 0).

    ``workspace``: the box the tags are in (a ``VisibilityMap``, a ``Scan``, or ``(min, max,
    resolution)`` in metres, world frame); it resolves the mirror ambiguity of a planar scan.
    Default: :func:`antenna_box`, the space below the antenna's positions down to the table.

    Returns the localized tags in EPC order (world frame, metres). Tags that could not be
    localized are reported with ``warnings.warn`` unless ``warn`` is false.
    """
    columns = reads_columns(reads)
    if workspace is None:
        workspace = antenna_box(columns)
    tags, unlocalized = _fusebot.localize_columns(columns, workspace)
    if warn:
        for epc, reason in unlocalized:
            _warnings.warn(f"tag {epc} not localized: {reason}", stacklevel=2)
    return tags
