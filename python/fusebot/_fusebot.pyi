"""Type stubs of the native module ``fusebot._fusebot`` (re-exported by ``fusebot`` and
``fusebot.sim``). Units: metres, radians, pixels; frames: world (z up, table at z = 0) and
camera (OpenCV axes); ``T_world_camera`` maps camera-frame points to the world frame."""

from os import PathLike
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike]
_Workspace = Union["VisibilityMap", "Scan", Tuple[Sequence[float], Sequence[float], float]]

__version__: str

class FusebotError(ValueError):
    """Bad input: the message names the file, the field and the value, as ``fusebot``'s."""

@final
class VisibilityMap:
    """A voxel map of a box of the world frame: unobserved / free / surface (log-odds)."""

    def __new__(
        cls, min: Sequence[float], max: Sequence[float], resolution: float
    ) -> "VisibilityMap":
        """The box ``[min, max]`` (world frame, metres) in cubes of ``resolution`` metres."""
    def integrate(
        self,
        depth: npt.NDArray[np.float32],
        K: npt.NDArray[np.float64],
        T_world_camera: npt.NDArray[np.float64],
        max_range: float = ...,
    ) -> int:
        """Integrates a depth frame (float32 (h, w), metres) seen with intrinsics ``K``
        (3 x 3, pixels) from ``T_world_camera`` (4 x 4); returns the rays integrated."""
    def classes(self) -> npt.NDArray[np.uint8]:
        """uint8 (nx, ny, nz): 0 unobserved, 1 free, 2 surface."""
    def uncertainty(self) -> npt.NDArray[np.float32]:
        """float32 (nx, ny, nz): the visual uncertainty C (1 unobserved at/above the table)."""
    def class_counts(self) -> Tuple[int, int, int]:
        """Voxels (unobserved, free, surface)."""
    @property
    def grid(self) -> Dict[str, Any]:
        """``min``, ``max`` (metres, world frame), ``resolution`` (metres), ``shape``."""
    @property
    def frames(self) -> int:
        """Frames integrated."""
    def save(self, path: _Path) -> Path:
        """Writes the classes as ``fusebot map --out PATH`` (``.npy`` + JSON sidecar)."""

@final
class Tag:
    """A localized RFID tag (world frame, metres)."""

    def __new__(
        cls,
        epc: str,
        position: Sequence[float],
        covariance: Optional[Sequence[Sequence[float]]] = None,
    ) -> "Tag": ...
    @property
    def epc(self) -> str: ...
    @property
    def position(self) -> Tuple[float, float, float]:
        """World frame, metres."""
    @property
    def covariance(self) -> Optional[npt.NDArray[np.float64]]:
        """3 x 3, m², or None."""
    @property
    def reads(self) -> Optional[int]: ...
    @property
    def residual_rms_m(self) -> Optional[float]:
        """Metres."""
    @property
    def method(self) -> Optional[str]: ...

@final
class Scan:
    """An opened scan directory (docs/formats.md)."""

    @property
    def root(self) -> Path: ...
    @property
    def frames(self) -> List[int]: ...
    @property
    def workspace(self) -> Dict[str, Any]:
        """``min``, ``max`` (metres, world frame), ``resolution`` (metres), ``shape``."""
    @property
    def max_range(self) -> float:
        """Metres."""
    @property
    def target_spec(self) -> Optional[Dict[str, Any]]:
        """``{"dims_m": (a, b, c) metres, "epc": str | None}`` or None."""
    @property
    def K(self) -> npt.NDArray[np.float64]:
        """3 x 3 intrinsics, pixels."""
    @property
    def image_size(self) -> Tuple[int, int]:
        """(width, height), pixels."""
    def depth(self, index: int) -> npt.NDArray[np.float32]:
        """float32 (h, w), metres."""
    def color(self, index: int) -> Optional[npt.NDArray[np.uint8]]:
        """uint8 (h, w, 3) RGB, or None."""
    def pose(self, index: int) -> npt.NDArray[np.float64]:
        """T_world_camera, 4 x 4."""
    def map(self) -> VisibilityMap:
        """Every frame integrated, as ``fusebot map``."""
    def reads(self) -> Optional[Dict[str, Any]]:
        """rfid.csv as columns (metres, radians, hertz; NaN where absent), or None."""
    def catalog(self) -> Dict[str, List[float]]:
        """``{epc: (a, b, c)}`` box sides, metres."""
    def tags(self, prefer_tags_json: bool = False) -> Tuple[List[Tag], List[Tuple[str, str]]]:
        """(tags, unlocalized (epc, reason)), as ``fusebot distribution`` gathers them."""
    def segment(self, index: int, ignore_masks: bool = False) -> npt.NDArray[np.uint16]:
        """uint16 (h, w) labels, as ``fusebot segment``."""
    def grasp_maps(
        self, index: int, model: str = "analytic", models: Optional[_Path] = None
    ) -> Dict[str, Any]:
        """``quality``, ``angle`` (radians), ``width`` (pixels): float32 (h, w); ``model``."""

def localize_columns(
    columns: Dict[str, Sequence[Any]], workspace: _Workspace
) -> Tuple[List[Tag], List[Tuple[str, str]]]: ...
def distribution(
    vis: VisibilityMap,
    tags: Sequence[Tag],
    catalog: Union[Scan, Dict[str, Sequence[float]]],
    target: Union[Scan, Dict[str, Any]],
    rf_kernel: str = "occupancy",
    target_kernel: str = "paper",
) -> npt.NDArray[np.float32]:
    """float32 (nx, ny, nz) over ``vis``'s grid, summing to 1."""

def segment(
    depth: npt.NDArray[np.float32],
    K: npt.NDArray[np.float64],
    T: npt.NDArray[np.float64],
    workspace: _Workspace,
) -> npt.NDArray[np.uint16]:
    """uint16 (h, w) instance labels (0 background), from depth inside ``workspace``."""

def grasp_maps(
    depth: npt.NDArray[np.float32],
    K: npt.NDArray[np.float64],
    T: npt.NDArray[np.float64],
    color: Optional[npt.NDArray[np.uint8]] = None,
    model: str = "analytic",
    models: Optional[_Path] = None,
) -> Dict[str, Any]:
    """``quality`` [0, 1], ``angle`` (radians), ``width`` (pixels): float32 (h, w); ``model``."""

def load_scan(dir: _Path) -> Scan: ...
def example_bag(path: _Path) -> None:
    """Writes the library's small synthetic ROS 2 recording (MCAP) to ``path``."""

def plan(
    scan: Union[Scan, _Path],
    frame: Optional[int] = None,
    config: Optional[_Path] = None,
    analytic: bool = False,
    models: Optional[_Path] = None,
    tau: Optional[float] = None,
    gamma: Optional[float] = None,
) -> Dict[str, Any]:
    """The document of ``fusebot plan``'s decision.json."""

@final
class Scenario:
    """A simulated scene: ``"default"``, ``"SUITE/CELL"`` or a scenario TOML file."""

    def __new__(
        cls,
        name: str = "default",
        seed: Optional[int] = None,
        burial: Optional[str] = None,
        faults: Optional[str] = None,
    ) -> "Scenario": ...
    @staticmethod
    def from_toml(text: str) -> "Scenario": ...
    @property
    def seed(self) -> int: ...
    @property
    def name(self) -> str: ...
    def toml(self) -> str: ...
    def render(
        self, out: _Path, seed: Optional[int] = None, phase_channels: Optional[int] = None
    ) -> Scan:
        """Writes the scene's scan to ``out`` as ``fusebot render`` and opens it."""

def run_episode(
    scenario: Scenario,
    policy: Any,
    seed: Optional[int] = None,
    config: Optional[_Path] = None,
    analytic: bool = False,
    models: Optional[_Path] = None,
) -> Dict[str, Any]:
    """``{"result": ..., "log": [...]}``, the step log of ``fusebot run``."""

def run_trial(
    cell: str,
    seed: int,
    policy: Any,
    config: Optional[_Path] = None,
    analytic: bool = False,
    models: Optional[_Path] = None,
    burial: str = "paper",
    faults: Optional[str] = None,
) -> Dict[str, Any]:
    """The results.jsonl record of ``fusebot bench``."""
