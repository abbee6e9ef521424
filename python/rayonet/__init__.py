"""rayonet: Ray-ONet single-image 3D reconstruction on any OpenCL device.

    import rayonet
    reconstructor = rayonet.Reconstructor()  # the bundled model, on the default device
    result = reconstructor.reconstruct("examples/images/chair.png", resolution=64)
    print(result.vertices.shape, result.faces.shape)
    result.write("chair.obj")

C++ errors are raised as rayonet.Error (a RuntimeError) with the library's message.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Callable, List, Optional, Sequence, Union

import numpy as np

from . import _rayonet
from ._rayonet import Cutout, Error, Reconstruction, TrainProgress, __version__

__all__ = ["Cutout", "Error", "Reconstruction", "Reconstructor", "TrainProgress", "Trainer", "__version__",
           "default_model_path", "devices"]

Error.__module__ = __name__  # shown as rayonet.Error in tracebacks

# A first run compiles its OpenCL programs on every core through worker processes (PoCL
# compiles one program at a time per process): this interpreter running rayonet._build_worker,
# found through the folder this package was imported from.
if sys.executable:
    _rayonet._set_build_worker_command([
        sys.executable, "-c",
        f"import sys; sys.path.insert(0, {str(Path(__file__).resolve().parent.parent)!r}); "
        "from rayonet._build_worker import main; sys.exit(main(sys.argv[1:]))"])

PathLike = Union[str, "os.PathLike[str]"]

# Where the wheel puts the bundled model; searched after $RAYONET_MODEL, before the C++ places.
_PACKAGE_MODELS = Path(__file__).resolve().parent / "models"


def default_model_path() -> str:
    """The bundled model rayonet-demo.safetensors: $RAYONET_MODEL when set, else the copy in
    this package, else where the C++ library looks (raises Error listing the places)."""
    return _rayonet.default_model_path([str(_PACKAGE_MODELS)])


def devices() -> List[dict]:
    """Every OpenCL device: index, name, platform, vendor, type ("gpu", "cpu", "other"),
    driver_version, opencl_c_version, compute_units, global_mem_bytes, selected."""
    return _rayonet.devices()


def _planar_rgb(image: np.ndarray) -> np.ndarray:
    """An HxWx3 uint8 or [0, 1] float image as the C++ API's [3, H, W] float32."""
    pixels = np.asarray(image)
    if pixels.ndim != 3 or pixels.shape[2] != 3:
        raise ValueError(f"image must be an HxWx3 array, not shape {pixels.shape}")
    if pixels.dtype == np.uint8:
        pixels = pixels.astype(np.float32) / 255.0
    elif np.issubdtype(pixels.dtype, np.floating):
        pixels = pixels.astype(np.float32)
        if pixels.size and not (np.isfinite(pixels).all() and pixels.min() >= 0.0 and pixels.max() <= 1.0):
            raise ValueError("a float image must hold values in [0, 1]")
    else:
        raise TypeError(f"image must be uint8 or float, not {pixels.dtype}")
    return np.ascontiguousarray(pixels.transpose(2, 0, 1))


class Reconstructor:
    """A model loaded onto one OpenCL device.

    model: a rayonet checkpoint (.safetensors); None takes the bundled model.
    device: an index from devices(), "cpu", "gpu" or part of a device or platform name;
    empty takes $RAYONET_DEVICE, else the first GPU, else the first CPU.
    """

    def __init__(self, model: Optional[PathLike] = None, device: str = "") -> None:
        self.model = default_model_path() if model is None else os.fspath(model)
        self._impl = _rayonet.Reconstructor(self.model, device)

    @property
    def device_name(self) -> str:
        return self._impl.device_name

    @property
    def image_size(self) -> int:
        """The network's square input size; other images are resized to it."""
        return self._impl.image_size

    def reconstruct(self, image: Union[PathLike, np.ndarray], resolution: Optional[int] = None,
                    threshold: Optional[float] = None, grid_size: Optional[int] = None,
                    scale: Optional[float] = None, cutout: Union[str, Cutout, None] = None,
                    progress: Optional[Callable[[int, int], None]] = None) -> Reconstruction:
        """A mesh from an image file or an HxWx3 array (uint8, or float in [0, 1]).

        resolution: S, the network is queried on S x S rays (default 128); threshold: on the
        occupancy probabilities (0.2); grid_size: marching cubes' grid (256); scale: s, camera
        distance over focal length (the model's default); cutout: "none", "rect" or "border"
        (GrabCut for photos); progress(done_rays, total_rays) after each ray batch.
        """
        options = _rayonet.ReconstructOptions()
        if resolution is not None:
            options.resolution = resolution
        if threshold is not None:
            options.threshold = threshold
        if grid_size is not None:
            options.grid_size = grid_size
        if scale is not None:
            options.scale = scale
        if cutout is not None:
            options.cutout = Cutout.__members__[cutout] if isinstance(cutout, str) else cutout
        if isinstance(image, (str, os.PathLike)):
            return self._impl.reconstruct_file(os.fspath(image), options, progress)
        return self._impl.reconstruct_pixels(_planar_rgb(image), options, progress)


class Trainer:
    """Training on a prepared dataset (`rayonet prepare`) into a run folder, as `rayonet train` does.

    config: a JSON config file (None: the SPEC defaults); overrides: "section.key=value"
    strings applied on top (e.g. "train.steps=500"); resume: continue the run in run_dir;
    init_encoder: a ResNet-18 converted by `rayonet import --encoder-init` (new runs only).
    """

    def __init__(self, data_dir: PathLike, run_dir: PathLike, config: Optional[PathLike] = None,
                 overrides: Sequence[str] = (), resume: bool = False, device: str = "",
                 init_encoder: Optional[PathLike] = None) -> None:
        self._impl = _rayonet.Trainer(os.fspath(data_dir), os.fspath(run_dir),
                                      "" if config is None else os.fspath(config), list(overrides), resume, device,
                                      "" if init_encoder is None else os.fspath(init_encoder))

    @property
    def step(self) -> int:
        """Steps taken so far (from the checkpoint when resumed)."""
        return self._impl.step

    @property
    def best_checkpoint(self) -> str:
        """run_dir/best.safetensors, a model for Reconstructor."""
        return self._impl.best_checkpoint

    def train(self, progress: Optional[Callable[[TrainProgress], None]] = None) -> float:
        """Trains to the configured number of steps, calling progress after every step;
        returns the best validation IoU."""
        return self._impl.train(progress)
