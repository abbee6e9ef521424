# Types of the extension module (python/src/module.cpp).
from typing import Callable, List, Optional

import numpy as np

__version__: str

class Error(RuntimeError): ...

def default_model_path(first_dirs: List[str] = ...) -> str: ...
def devices() -> List[dict]: ...
def _set_build_worker_command(command: List[str]) -> None: ...
def _build_worker_command() -> List[str]: ...
def _serve_build_requests(device_index: int, cache_dir: str) -> int: ...

class Cutout:
    none: "Cutout"
    rect: "Cutout"
    border: "Cutout"
    __members__: dict

class ReconstructOptions:
    resolution: int
    grid_size: int
    threshold: float
    ray_batch: int
    scale: float
    cutout: Cutout
    def __init__(self) -> None: ...

class Reconstruction:
    @property
    def vertices(self) -> np.ndarray: ...  # [N, 3] float32, camera frame (x right, y down, z forward)
    @property
    def faces(self) -> np.ndarray: ...  # [F, 3] int32, counter-clockwise seen from outside
    @property
    def probabilities(self) -> np.ndarray: ...  # [S, S, M] float32: [v, u, sample] along each ray
    resolution: int
    samples: int
    depth_min: float
    depth_max: float
    network_ms: float
    meshing_ms: float
    def write(self, path: str) -> None: ...  # .obj, .ply or .off by the extension

class Reconstructor:
    def __init__(self, model: str, device: str = "") -> None: ...
    @property
    def device_name(self) -> str: ...
    @property
    def image_size(self) -> int: ...
    def reconstruct_file(self, path: str, options: ReconstructOptions,
                         progress: Optional[Callable[[int, int], None]] = None) -> Reconstruction: ...
    def reconstruct_pixels(self, planar_rgb: np.ndarray, options: ReconstructOptions,
                           progress: Optional[Callable[[int, int], None]] = None) -> Reconstruction: ...

class TrainProgress:
    step: int
    steps: int
    loss: float
    images_per_s: float
    eta_s: float
    validated: bool
    val_iou: float
    best_val_iou: float

class Trainer:
    def __init__(self, data_dir: str, run_dir: str, config_path: str, overrides: List[str], resume: bool,
                 device: str) -> None: ...
    @property
    def step(self) -> int: ...
    @property
    def best_checkpoint(self) -> str: ...
    def train(self, progress: Optional[Callable[[TrainProgress], None]] = None) -> float: ...
