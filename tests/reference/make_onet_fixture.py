"""Writes the fixtures of the .npy / .npz readers and the ONet layout reader:

  tests/fixtures/npy/        one .npy per supported dtype and order, header versions 1.0-3.0,
                             and files rayonet must reject (big-endian, object, structured,
                             complex); expected.json holds the valid arrays' values (C order)
  tests/fixtures/onet_tiny/  the ONet / 3D-R2N2 preprocessed layout for two analytic shapes
                             (a box and a sphere, one category each), 2 views per model,
                             2000-2001 points; expected.json holds what the reader must return
  tests/fixtures/onet_broken/ model folders the reader must reject, one reason each
  tests/fixtures/shapenet_tiny/ the paper's inputs for two analytic shapes in real ShapeNet
                             categories (a box as a car, a sphere as an airplane), 3 views each:
                               onet/          ONet's layout (img_choy2016 JPEGs, cameras.npz,
                                              points.npz, pointcloud.npz, .lst, metadata.yaml)
                               shapenet_v1/   <synset>/<model>/model.obj in the original frame
                               r2n2/          3D-R2N2's <synset>/<model>/rendering/ (NN.png
                                              RGBA, rendering_metadata.txt)
                             cameras.npz is derived from rendering_metadata.txt the way ONet's
                             conversion script does (written here from its formulas);
                             points.npz holds the analytic occupancy in the normalised frame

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
SHAPENET = FIXTURES / "shapenet_tiny"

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


def write_huge_claim():
    """A deflated points.npz whose first member claims 2 GiB uncompressed (local and central
    headers agree, so the archive opens): the reader must refuse before allocating."""
    import io
    import struct
    import zipfile
    folder = BROKEN / "huge_claim"
    folder.mkdir(parents=True)
    members = io.BytesIO()
    with zipfile.ZipFile(members, "w", zipfile.ZIP_DEFLATED) as z:
        for name, a in [("points", np.zeros((16, 3), dtype=np.float16)), ("loc", np.zeros(3, dtype=np.float32))]:
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, a)
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))  # deterministic
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, buffer.getvalue())
    data = bytearray(members.getvalue())
    claim = struct.pack("<I", 2**31)
    local = data.index(b"PK\x03\x04")
    data[local + 22:local + 26] = claim
    central = data.index(b"PK\x01\x02")
    data[central + 24:central + 28] = claim
    (folder / "points.npz").write_bytes(bytes(data))


# --- ShapeNet-layout tree -------------------------------------------------------------------

CHOY_MAX_CAMERA_DISTANCE = 1.75
# Blender's camera rotation as 3D-R2N2's renders stored it (float noise included).
CHOY_CAM_ROT = np.array([[1.910685676922942e-15, 4.371138828673793e-08, 1.0],
                         [1.0, -4.371138828673793e-08, -0.0],
                         [4.371138828673793e-08, 1.0, -4.371138828673793e-08]])


def choy_world_mat(azimuth, elevation, distance_ratio):
    """[R|t] of 3D-R2N2's Blender camera in ShapeNet's obj frame (ONet's cameras.npz)."""
    a, e = np.radians(-azimuth), np.radians(-elevation)
    rig = np.array([[np.cos(a) * np.cos(e), -np.sin(a), np.cos(a) * np.sin(e)],
                    [np.sin(a) * np.cos(e), np.cos(a), np.sin(a) * np.sin(e)],
                    [-np.sin(e), 0, np.cos(e)]]).T
    flip = np.diag([1.0, -1.0, -1.0])
    rotation = flip @ CHOY_CAM_ROT.T @ rig
    translation = flip @ (-CHOY_CAM_ROT.T @ np.array([distance_ratio * CHOY_MAX_CAMERA_DISTANCE, 0, 0]))
    obj_to_blender = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # Blender's OBJ import
    return np.concatenate([rotation @ obj_to_blender, translation[:, None]], axis=1)


def box_mesh(centre, half):
    """12 triangles, outward, each face with its own 4 vertices (as ShapeNet's exports)."""
    vertices, faces = [], []
    for axis in range(3):
        for side in (-1.0, 1.0):
            u, v = [(1, 2), (2, 0), (0, 1)][axis]
            if side < 0:
                u, v = v, u
            base = len(vertices)
            for du, dv in [(-1, -1), (1, -1), (1, 1), (-1, 1)]:
                p = np.zeros(3)
                p[axis], p[u], p[v] = side, du, dv
                vertices.append(centre + p * half)
            faces += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(vertices), np.array(faces)


def sphere_mesh(centre, radius, rings=24, segments=48):
    """A UV sphere, outward (CCW seen from outside)."""
    vertices = [centre + [0, radius, 0]]
    for i in range(1, rings):
        theta = np.pi * i / rings
        for j in range(segments):
            phi = 2 * np.pi * j / segments
            vertices.append(centre + radius * np.array([np.sin(theta) * np.sin(phi), np.cos(theta),
                                                        np.sin(theta) * np.cos(phi)]))
    vertices.append(centre - [0, radius, 0])
    faces = []
    ring = lambda i, j: 1 + (i - 1) * segments + j % segments
    for j in range(segments):
        faces.append((0, ring(1, j), ring(1, j + 1)))
        faces.append((len(vertices) - 1, ring(rings - 1, j + 1), ring(rings - 1, j)))
    for i in range(1, rings - 1):
        for j in range(segments):
            a, b, c, d = ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1)
            faces += [(a, b, c), (a, c, d)]
    return np.array(vertices), np.array(faces)


def write_obj(path, vertices, faces):
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["# rayonet fixture (ShapeNet v1 layout)"]
    lines += [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")


def render_silhouette(surface_original, normals, K, world_mat):
    """RGBA: shaded dots of dense surface samples over a transparent background."""
    cam = surface_original @ world_mat[:, :3].T + world_mat[:, 3]
    pix = cam @ K.T
    xy = np.floor(pix[:, :2] / pix[:, 2:]).astype(int)
    light = np.clip(np.abs(normals @ world_mat[:, :3].T @ np.array([0.3, -0.5, -0.8])), 0.2, 1.0)
    order = np.argsort(-cam[:, 2])  # far first, near drawn last
    image = np.zeros((IMAGE_SIZE, IMAGE_SIZE, 4), dtype=np.uint8)
    for k in order:
        x, y = xy[k]
        if 0 <= x < IMAGE_SIZE and 0 <= y < IMAGE_SIZE:
            image[y, x] = (int(60 * light[k]), int(110 * light[k]), int(200 * light[k]), 255)
    return image


def write_shapenet_model(category, name, vertices, faces, loc, scale, occupancy_of, surface, normals, viewpoints,
                         seed, n_points):
    rng = np.random.default_rng(seed)
    write_obj(SHAPENET / "shapenet_v1" / category / name / "model.obj", vertices, faces)
    rendering = SHAPENET / "r2n2" / category / name / "rendering"
    rendering.mkdir(parents=True)
    onet = SHAPENET / "onet" / category / name
    (onet / "img_choy2016").mkdir(parents=True)
    (rendering / "rendering_metadata.txt").write_text(
        "".join(f"{az} {el} 0 {ratio} 25\n" for az, el, ratio in viewpoints))
    cameras = {}
    for i, (az, el, ratio) in enumerate(viewpoints):
        world = choy_world_mat(az, el, ratio)
        cameras[f"camera_mat_{i}"] = K_PIXELS
        cameras[f"world_mat_{i}"] = world
        rgba = render_silhouette(surface * scale + loc, normals, K_PIXELS, world)
        Image.fromarray(rgba, "RGBA").save(rendering / f"{i:02d}.png")
        rgb = np.where(rgba[..., 3:] > 0, rgba[..., :3], 255).astype(np.uint8)  # ONet's JPEGs: on white
        Image.fromarray(rgb).save(onet / "img_choy2016" / f"{i:03d}.jpg", quality=90)
    np.savez(onet / "img_choy2016" / "cameras.npz", **cameras)
    points = rng.uniform(-0.55, 0.55, (n_points, 3)).astype(np.float16)
    occupied = occupancy_of(points.astype(np.float64))
    loc32, scale32 = np.asarray(loc, dtype=np.float32), np.float32(scale)
    np.savez(onet / "points.npz", points=points, occupancies=np.packbits(occupied), loc=loc32, scale=scale32)
    pick = rng.choice(len(surface), 1500, replace=False)
    np.savez(onet / "pointcloud.npz", points=surface[pick].astype(np.float16),
             normals=normals[pick].astype(np.float16), loc=loc32, scale=scale32)
    for split in ("train", "val", "test"):
        (onet.parent / f"{split}.lst").write_text(name + "\n")
    return {"loc": loc32.astype(np.float64).tolist(), "scale": float(scale32), "points": n_points,
            "occupied": int(occupied.sum()), "views": [list(v) for v in viewpoints]}


def write_shapenet_tree():
    shutil.rmtree(SHAPENET, ignore_errors=True)
    rng = np.random.default_rng(5)
    car, airplane = "02958343", "02691156"
    (SHAPENET / "onet").mkdir(parents=True)
    metadata = {airplane: {"id": airplane, "name": "airplane,aeroplane,plane"}, car: {"id": car, "name": "car,auto"}}
    (SHAPENET / "onet" / "metadata.yaml").write_text(json.dumps(metadata, indent=4) + "\n")
    expected = {}

    centre, half = np.array([0.1, 0.05, -0.02]), np.array([0.3, 0.2, 0.1])
    loc, scale = centre, 2 * half.max()
    # Area-weighted samples of the box's faces, about its centre (normalised: / scale).
    areas = np.array([half[1] * half[2], half[0] * half[2], half[0] * half[1]])
    axis = rng.choice(3, 20000, p=areas / areas.sum())
    side = rng.choice([-1.0, 1.0], 20000)
    surface = rng.uniform(-1, 1, (20000, 3)) * half
    surface[np.arange(20000), axis] = side * half[axis]
    normals = np.zeros((20000, 3))
    normals[np.arange(20000), axis] = side
    vertices, faces = box_mesh(centre, half)
    expected[f"{car}/box0"] = write_shapenet_model(
        car, "box0", vertices, faces, loc, scale, lambda p: np.all(np.abs(p) <= half / scale, axis=1),
        surface / scale, normals, [(30.5, 25.3, 0.8), (151.2, 28.9, 0.7), (262.7, 26.1, 0.75)],
        seed=11, n_points=4000)

    centre, radius = np.array([0.0, 0.1, 0.0]), 0.35
    loc, scale = centre, 2 * radius
    normals = rng.normal(size=(20000, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    vertices, faces = sphere_mesh(centre, radius)
    expected[f"{airplane}/sphere0"] = write_shapenet_model(
        airplane, "sphere0", vertices, faces, loc, scale, lambda p: np.linalg.norm(p, axis=1) <= 0.5,
        0.5 * normals, normals, [(10.0, 27.0, 0.85), (200.4, 25.9, 0.66), (305.0, 29.5, 0.72)],
        seed=12, n_points=4000)
    (SHAPENET / "expected.json").write_text(json.dumps(expected, indent=1) + "\n")


if __name__ == "__main__":
    write_npy_cases()
    write_onet_tree()
    write_broken_models()
    write_huge_claim()
    write_shapenet_tree()
    dirs = (NPY, ONET, BROKEN, SHAPENET)
    total = sum(p.stat().st_size for d in dirs for p in d.rglob("*") if p.is_file())
    print(f"wrote {', '.join(str(d) for d in dirs)}: {total / 1024:.0f} KiB")
