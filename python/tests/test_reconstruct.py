"""Reconstruction through the Python package with the bundled model on the real device."""
import os
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

import rayonet
from conftest import CHAIR, REPO

RESOLUTION = 16  # 16 x 16 rays: fast, and still a mesh of the chair


def png_bytes(pixels):
    """An 8-bit RGB PNG of an HxWx3 uint8 array (no filter), written with zlib alone."""
    height, width, _ = pixels.shape

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    rows = b"".join(b"\0" + pixels[y].tobytes() for y in range(height))
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b"")


def test_devices_lists_the_selected_device():
    devices = rayonet.devices()
    assert devices
    for d in devices:
        assert {"index", "name", "platform", "type", "selected"} <= d.keys()
        assert d["type"] in ("gpu", "cpu", "other")
    assert sum(d["selected"] for d in devices) == 1


def test_the_bundled_model_is_the_default(reconstructor):
    assert Path(reconstructor.model).name == "rayonet-demo.safetensors"
    assert os.path.getsize(reconstructor.model) == os.path.getsize(REPO / "models" / "rayonet-demo.safetensors")
    assert reconstructor.image_size > 0
    assert reconstructor.device_name


def test_rayonet_model_wins(monkeypatch, tmp_path):
    other = tmp_path / "other.safetensors"
    other.write_bytes(b"x")
    monkeypatch.setenv("RAYONET_MODEL", str(other))
    assert rayonet.default_model_path() == str(other)


def test_a_file_gives_a_mesh_and_its_probabilities(reconstructor, tmp_path):
    calls = []
    r = reconstructor.reconstruct(str(CHAIR), resolution=RESOLUTION, grid_size=32,
                                  progress=lambda done, total: calls.append((done, total)))
    assert r.vertices.dtype == np.float32 and r.vertices.ndim == 2 and r.vertices.shape[1] == 3
    assert r.faces.dtype == np.int32 and r.faces.shape[1] == 3
    assert len(r.faces) > 0
    assert r.faces.min() >= 0 and r.faces.max() < len(r.vertices)
    assert r.probabilities.dtype == np.float32
    assert r.probabilities.shape == (RESOLUTION, RESOLUTION, r.samples)
    assert 0.0 <= r.probabilities.min() and r.probabilities.max() <= 1.0
    assert r.probabilities.max() > 0.2  # the chair is there
    assert calls and calls[-1] == (RESOLUTION * RESOLUTION, RESOLUTION * RESOLUTION)

    out = tmp_path / "chair.obj"
    r.write(str(out))
    text = out.read_text()
    assert text.count("\nf ") + text.startswith("f ") == len(r.faces)


def test_an_array_gives_what_its_file_gives(reconstructor, tmp_path):
    # A dark block on white, 90 x 70, written as a PNG (which the C++ reader reads).
    pixels = np.full((70, 90, 3), 255, np.uint8)
    pixels[15:60, 25:65] = (90, 60, 40)
    path = tmp_path / "block.png"
    path.write_bytes(png_bytes(pixels))
    from_file = reconstructor.reconstruct(path, resolution=RESOLUTION, grid_size=32)
    from_uint8 = reconstructor.reconstruct(pixels, resolution=RESOLUTION, grid_size=32)
    from_float = reconstructor.reconstruct(pixels / 255.0, resolution=RESOLUTION, grid_size=32)
    np.testing.assert_array_equal(from_uint8.probabilities, from_file.probabilities)
    np.testing.assert_allclose(from_float.probabilities, from_uint8.probabilities, atol=1e-6)


def test_a_threshold_above_every_probability_leaves_the_mesh_empty(reconstructor):
    highest = reconstructor.reconstruct(CHAIR, resolution=RESOLUTION, grid_size=32).probabilities.max()
    assert highest < 1.0
    r = reconstructor.reconstruct(CHAIR, resolution=RESOLUTION, grid_size=32, threshold=(highest + 1.0) / 2)
    assert r.vertices.shape == (0, 3) and r.faces.shape == (0, 3)


def test_errors_carry_the_cpp_message(reconstructor, tmp_path):
    missing = tmp_path / "missing.png"
    with pytest.raises(rayonet.Error, match="missing.png"):
        reconstructor.reconstruct(missing, resolution=RESOLUTION)
    assert issubclass(rayonet.Error, RuntimeError)
    with pytest.raises(rayonet.Error, match="nosuch.safetensors"):
        rayonet.Reconstructor(tmp_path / "nosuch.safetensors")
    with pytest.raises(rayonet.Error, match="nosuch"):
        rayonet.Reconstructor(device="nosuch")
    with pytest.raises(ValueError):
        reconstructor.reconstruct(np.zeros((8, 8), np.uint8))
    with pytest.raises(ValueError):
        reconstructor.reconstruct(np.full((8, 8, 3), 2.0))
