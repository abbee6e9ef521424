"""Writes the fixtures of the .npy / .npz readers and the ONet layout reader:

  tests/fixtures/npy/        one .npy per supported dtype and order, header versions 1.0-3.0,
                             and files rayonet must reject (big-endian, object, structured,
                             complex); expected.json holds the valid arrays' values (C order)
  tests/fixtures/onet_tiny/  the ONet / 3D-R2N2 preprocessed layout for two analytic shapes
                             (a box and a sphere, one category each), 2 views per model,
                             2000-2001 points; expected.json holds what the reader must return
  tests/fixtures/onet_broken/ model folders the reader must reject, one reason each

    /work/venv-torch/bin/pip install numpy pillow
    /work/venv-torch/bin/python tests/reference/make_onet_fixture.py

Deterministic (fixed seeds); CI needs no Python: the output is committed and read by
tests/io/test_npy.cpp, tests/io/test_npz.cpp and tests/data/test_onet_layout.cpp.
"""
import json
import pathlib
import shutil

import numpy as np
from PIL import Image

FIXTURES = pathlib.Path(__file__).resolve().parents[1] / "fixtures"
NPY = FIXTURES / "npy"
ONET = FIXTURES / "onet_tiny"
BROKEN = FIXTURES / "onet_broken"

IMAGE_SIZE = 137
FOCAL_PIXELS = 149.84375  # 3D-R2N2's renders (SPEC 2)
K_PIXELS = np.array([[FOCAL_PIXELS, 0, IMAGE_SIZE / 2], [0, FOCAL_PIXELS, IMAGE_SIZE / 2], [0, 0, 1]])
# The same camera mapping to [-1, 1]^2 instead of [0, 137]^2 (ONet's fix_K_camera applied).
K_NORMALISED = np.array([[2 / IMAGE_SIZE, 0, -1], [0, 2 / IMAGE_SIZE, -1], [0, 0, 1]]) @ K_PIXELS


def values_of(a):
    """C-order values as JSON numbers (booleans as 0/1)."""
    return np.ascontiguousarray(a).reshape(-1).astype(np.float64 if a.dtype.kind == "f" else np.int64).tolist()


def write_npy_cases():
    shutil.rmtree(NPY, ignore_errors=True)
    NPY.mkdir(parents=True)
    f4 = (np.arange(24, dtype=np.float32) * 0.25 - 3).reshape(2, 3, 4)
    valid = {
        "f2": np.array([[0.5, -1.25, 1000], [65504, 2.0**-14, -2]], dtype=np.float16),
        "f4": f4,
        "f4_fortran": np.asfortranarray(f4),
        "f8": np.array([1 / 3, -2.5e10, 1e-30]),
        "i4": np.array([[-(2**31), 0], [7, 2**31 - 1]], dtype=np.int32),
        "i8": np.array([-(2**40), 5, 2**40], dtype=np.int64),
        "u1": np.arange(0, 256, 51, dtype=np.uint8),
        "u1_fortran": np.asfortranarray((np.arange(6, dtype=np.uint8) * 40).reshape(2, 3)),
        "b1": np.array([[True, False, True], [False, False, True]]),
        "scalar": np.array(0.75, dtype=np.float32),
        "empty": np.zeros((0, 3), dtype=np.float32),
    }
    expected = {}
    for name, a in valid.items():
        np.save(NPY / f"{name}.npy", a)
        expected[name] = {"descr": a.dtype.str, "shape": list(a.shape), "values": values_of(a)}
    for version in [(2, 0), (3, 0)]:
        name = f"v{version[0]}"
        with open(NPY / f"{name}.npy", "wb") as f:
            np.lib.format.write_array(f, f4, version=version)
        expected[name] = {"descr": "<f4", "shape": list(f4.shape), "values": values_of(f4)}
    np.save(NPY / "big_endian.npy", np.array([1, 2], dtype=">f4"))
    np.save(NPY / "object.npy", np.array([{"a": 1}, None], dtype=object), allow_pickle=True)
    np.save(NPY / "structured.npy", np.zeros(2, dtype=[("x", "<f4"), ("y", "<i4")]))
    np.save(NPY / "complex.npy", np.array([1 + 2j], dtype=np.complex64))
    (NPY / "expected.json").write_text(json.dumps(expected, indent=1) + "\n")


def rotation(axis, degrees):
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def box_shape(rng, n_points, n_surface):
    """A box of half extents (0.3, 0.2, 0.1) about (0.1, 0.05, -0.02) in the original frame."""
    centre, half = np.array([0.1, 0.05, -0.02]), np.array([0.3, 0.2, 0.1])
    loc, scale = centre, 2 * half.max()  # ONet: bounding-box centre, longest edge
    half_n = half / scale
    points = rng.uniform(-0.55, 0.55, (n_points, 3))
    occupied = np.all(np.abs(points) <= half_n, axis=1)
    # Area-weighted surface samples: pick a face (axis a, side +-1), then a point on it.
    areas = np.array([half_n[1] * half_n[2], half_n[0] * half_n[2], half_n[0] * half_n[1]])
    axis = rng.choice(3, n_surface, p=areas / areas.sum())
    side = rng.choice([-1.0, 1.0], n_surface)
    surface = rng.uniform(-1, 1, (n_surface, 3)) * half_n
    normals = np.zeros((n_surface, 3))
    surface[np.arange(n_surface), axis] = side * half_n[axis]
    normals[np.arange(n_surface), axis] = side
    return loc, scale, points, occupied, surface, normals


def sphere_shape(rng, n_points, n_surface):
    """A sphere of radius 0.35 about (0, 0.1, 0) in the original frame."""
    loc, scale = np.array([0.0, 0.1, 0.0]), 0.7
    points = rng.uniform(-0.55, 0.55, (n_points, 3))
    occupied = np.linalg.norm(points, axis=1) <= 0.5
    normals = rng.normal(size=(n_surface, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return loc, scale, points, occupied, 0.5 * normals, normals


def draw_view(path, surface_original, K, world_mat):
    """The surface samples projected as dark dots on white (enough to see the shape)."""
    cam = surface_original @ world_mat[:, :3].T + world_mat[:, 3]
    pix = cam @ K.T
    xy = np.floor(pix[:, :2] / pix[:, 2:]).astype(int)
    image = np.full((IMAGE_SIZE, IMAGE_SIZE, 3), 255, dtype=np.uint8)
    inside = np.all((xy >= 0) & (xy < IMAGE_SIZE), axis=1)
    image[xy[inside, 1], xy[inside, 0]] = (40, 60, 90)
    Image.fromarray(image).save(path, quality=90)


def write_model(folder, shape, seed, n_points, cameras, camera_dtype, normalised_k, fortran_view, compressed):
    rng = np.random.default_rng(seed)
    loc, scale, points, occupied, surface, normals = shape(rng, n_points, 2000)
    images = folder / "img_choy2016"
    images.mkdir(parents=True)
    arrays, expected_views = {}, []
    for i, (R, t) in enumerate(cameras):
        K = (K_NORMALISED if normalised_k else K_PIXELS).astype(camera_dtype)
        world = np.concatenate([R, np.reshape(t, (3, 1))], axis=1).astype(camera_dtype)
        arrays[f"camera_mat_{i}"] = K
        arrays[f"world_mat_{i}"] = np.asfortranarray(world) if i == fortran_view else world
        draw_view(images / f"{i:03d}.jpg", surface * scale + loc, K_PIXELS, world.astype(np.float64))
        expected_views.append({"K_pixels": K_PIXELS.reshape(-1).tolist(),
                               "world_mat": world.astype(np.float32).reshape(-1).astype(np.float64).tolist()})
    (np.savez_compressed if compressed else np.savez)(images / "cameras.npz", **arrays)

    points16, surface16, normals16 = (a.astype(np.float16) for a in (points, surface, normals))
    loc32, scale32 = loc.astype(np.float32), np.float32(scale)
    np.savez(folder / "points.npz", points=points16, occupancies=np.packbits(occupied), loc=loc32, scale=scale32)
    np.savez_compressed(folder / "pointcloud.npz", points=surface16, normals=normals16, loc=loc32, scale=scale32)
    return {
        "views": expected_views,
        "points": n_points,
        "occupied": int(occupied.sum()),
        "occupancy_head": occupied[:16].astype(int).tolist(),
        "points_head": points16[:2].astype(np.float64).reshape(-1).tolist(),
        "surface_points": len(surface16),
        "surface_head": surface16[:2].astype(np.float64).reshape(-1).tolist(),
        "normals_head": normals16[:2].astype(np.float64).reshape(-1).tolist(),
        "loc": loc32.astype(np.float64).tolist(),
        "scale": float(scale32),
    }


def write_onet_tree():
    shutil.rmtree(ONET, ignore_errors=True)
    ONET.mkdir(parents=True)
    box, sphere = "99990001", "99990002"
    metadata = {box: {"id": box, "name": "box,cuboid"}, sphere: {"id": sphere, "name": "sphere"}}
    (ONET / "metadata.yaml").write_text(json.dumps(metadata, indent=4) + "\n")  # ONet ships JSON
    expected = {"metadata": {k: v["name"] for k, v in metadata.items()}, "models": {}}

    # box0: float32 cameras, K in pixels, deflated; view 0 is the hand-checked case
    # (R = I, t = (0, 0, 2)). 2001 points: the packed occupancy ends in a partial byte.
    expected["models"][f"{box}/box0"] = write_model(
        ONET / box / "box0", box_shape, seed=1, n_points=2001,
        cameras=[(np.eye(3), [0, 0, 2]), (rotation(1, 30) @ rotation(0, 25), [0.01, -0.03, 1.4])],
        camera_dtype=np.float32, normalised_k=False, fortran_view=None, compressed=True)
    # sphere0: float64 cameras, K normalised to [-1, 1], stored; world_mat_1 in Fortran order.
    expected["models"][f"{sphere}/sphere0"] = write_model(
        ONET / sphere / "sphere0", sphere_shape, seed=2, n_points=2000,
        cameras=[(rotation(0, 20) @ rotation(1, 45), [0.05, -0.02, 1.8]), (rotation(1, -70), [0, 0.1, 1.6])],
        camera_dtype=np.float64, normalised_k=True, fortran_view=1, compressed=False)

    # ONet's lists: one name a line, the last line without a newline or with one.
    (ONET / box / "train.lst").write_text("box0")
    (ONET / box / "val.lst").write_text("")
    (ONET / box / "test.lst").write_text("box0\n")
    (ONET / sphere / "train.lst").write_text("sphere0")
    (ONET / sphere / "val.lst").write_text("")
    (ONET / sphere / "test.lst").write_text("sphere0\nabsent0\n")  # absent0 has no folder
    (ONET / "expected.json").write_text(json.dumps(expected, indent=1) + "\n")


def write_broken_models():
    """Models whose files the reader must reject, each for one reason."""
    shutil.rmtree(BROKEN, ignore_errors=True)
    world = np.concatenate([np.eye(3), [[0], [0], [2]]], axis=1)
    off_centre = K_PIXELS.copy()
    off_centre[:2, 2] = 10
    folder = BROKEN / "principal_point" / "img_choy2016"
    folder.mkdir(parents=True)
    np.savez(folder / "cameras.npz", camera_mat_0=off_centre, world_mat_0=world)
    folder = BROKEN / "no_intrinsics" / "img_choy2016"
    folder.mkdir(parents=True)
    np.savez(folder / "cameras.npz", camera_mat_0=K_PIXELS, world_mat_0=world, world_mat_1=world)
    folder = BROKEN / "unpacked_occupancy"
    folder.mkdir(parents=True)
    points = np.zeros((16, 3), dtype=np.float16)
    np.savez(folder / "points.npz", points=points, occupancies=np.ones(16, dtype=bool),
             loc=np.zeros(3, dtype=np.float32), scale=np.float32(1))
    np.savez(folder / "pointcloud.npz", points=points, normals=points[:8],
             loc=np.zeros(3, dtype=np.float32), scale=np.float32(1))


if __name__ == "__main__":
    write_npy_cases()
    write_onet_tree()
    write_broken_models()
    total = sum(p.stat().st_size for d in (NPY, ONET, BROKEN) for p in d.rglob("*") if p.is_file())
    print(f"wrote {NPY}, {ONET} and {BROKEN}: {total / 1024:.0f} KiB")
