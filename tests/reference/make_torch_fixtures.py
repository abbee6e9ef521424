"""Writes tests/fixtures/torch/: small files that torch.save wrote, for the C++ reader of
PyTorch checkpoints (core/io/torch_checkpoint.cpp), and hostile ones it must refuse.

    /path/to/venv-with-torch/bin/python tests/reference/make_torch_fixtures.py

- tiny_occnet.pt / tiny_occnet_legacy.pt: a tiny Ray-ONet (Config.tiny()) in the Occupancy
  Networks checkpoint layout ({'model': state_dict, 'optimizer': Adam state, 'epoch_it', 'it',
  'loss_val_best'}), in the zip format and in the legacy format (PyTorch < 1.6, the authors'
  1.4; this one with Adam moments); tiny_state_dict.safetensors holds the same state_dict.
- views.pt / views_legacy.pt: tensors that share a storage, transposed, offset slices, fp16,
  fp64 and int64; views.safetensors holds their values, contiguous (floats as float32).
- resnet_tiny_fp16.pth: a torchvision ResNet-18 state dict (its key names, 1000-class fc
  included) at the tiny config's widths in fp16, for `rayonet import --encoder-init` (a real
  ResNet-18 is 45 MB); resnet_tiny_encoder.safetensors: the encoder.features.* tensors it
  must give, as float32.
- dataparallel.pt: a state_dict whose names carry nn.DataParallel's "module." prefix.
- hostile_*: pickles that must be refused, written with the pickle module and never loaded.

tiny_config.json (written by hand, not by this script) is ModelConfig::tiny() as a `--config`
file for `rayonet import`. CI needs no PyTorch: the files are committed.
"""
import collections
import io
import os
import pathlib
import pickle
import struct
import zipfile

import torch
from safetensors.torch import save_file

from rayonet_reference import Config, RayONet, ResNet18Trunk

OUT = pathlib.Path(__file__).resolve().parents[1] / "fixtures" / "torch"


def occnet_checkpoint(adam_step):
    torch.manual_seed(20261216)
    model = RayONet(Config.tiny())
    with torch.no_grad():
        for name, t in model.state_dict().items():
            if name.endswith("num_batches_tracked"):
                t.fill_(5)
            elif name.endswith("running_var"):
                t.uniform_(0.5, 1.5)
            else:
                fan_in = t[0].numel() if t.dim() > 1 else 4
                t.uniform_(-1.0, 1.0).mul_(fan_in ** -0.5)
    # With adam_step, one Adam step so the optimizer entry holds the moments a trained
    # checkpoint's does (three times the model's size); without, only its param_groups.
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-4)
    state = {k: v.clone() for k, v in model.state_dict().items()}
    if adam_step:
        sum(p.sum() for p in model.parameters()).backward()
        optimizer.step()
        model.load_state_dict(state)
    return {"model": model.state_dict(), "optimizer": optimizer.state_dict(), "epoch_it": 12, "it": 3400,
            "loss_val_best": 0.25}, state


def views():
    base = torch.arange(24, dtype=torch.float32).reshape(4, 6) / 7
    doubles = torch.linspace(-1, 1, 10, dtype=torch.float64)
    return {"base": base, "transposed": base.t(), "slice": base[1:3, 2:5], "column": base[:, 4],
            "scalar": base[2, 3], "half": (base * 3).half()[::2], "double": doubles[3:8],
            "long": torch.tensor([[7, -2], [2 ** 40, 0]], dtype=torch.int64).t()}


def resnet_tiny():
    torch.manual_seed(18)
    state = ResNet18Trunk(Config.tiny().widths).state_dict()
    for k, v in state.items():
        if v.is_floating_point():
            v.normal_()
    state["fc.weight"] = torch.randn(1000, Config.tiny().widths[-1])  # dropped by the import
    state["fc.bias"] = torch.randn(1000)
    return {k: v.half() if v.is_floating_point() else v for k, v in state.items()}


# ---- hostile pickles: crafted with a pickler whose persistent ids and tensor rebuilds we choose ----
class Storage:
    def __init__(self, key, storage_type, numel):
        self.key, self.storage_type, self.numel = key, storage_type, numel


class View:
    def __init__(self, storage, offset, size, stride):
        self.args = (storage, offset, size, stride, False, collections.OrderedDict())


class CraftingPickler(pickle.Pickler):
    legacy = False  # the legacy format's persistent ids carry a sixth field, view_metadata

    def persistent_id(self, obj):
        if isinstance(obj, Storage):
            return ("storage", obj.storage_type, obj.key, "cpu", obj.numel) + ((None,) if self.legacy else ())
        return None

    def reducer_override(self, obj):
        if isinstance(obj, View):
            return torch._utils._rebuild_tensor_v2, obj.args
        return NotImplemented


class Evil:
    def __reduce__(self):
        return os.system, ("echo this must never run",)


def craft_zip(path, obj, storages):
    buf = io.BytesIO()
    CraftingPickler(buf, protocol=2).dump(obj)
    stem = pathlib.Path(path).stem
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:
        z.writestr(f"{stem}/data.pkl", buf.getvalue())
        z.writestr(f"{stem}/byteorder", "little")
        for key, data in storages.items():
            z.writestr(f"{stem}/data/{key}", data)
        z.writestr(f"{stem}/version", "3\n")


def legacy_with_main_pickle(path, main_pickle, keys, storages):
    with open(path, "wb") as f:
        for header in (0x1950A86A20F9469CFC6C, 1001,
                       {"protocol_version": 1001, "little_endian": True,
                        "type_sizes": {"short": 2, "int": 4, "long": 4}}):
            pickle.dump(header, f, protocol=2)
        f.write(main_pickle)
        pickle.dump(keys, f, protocol=2)
        for count, data in storages:
            f.write(struct.pack("<q", count))
            f.write(data)


def hostile():
    four = struct.pack("<4f", 1, 2, 3, 4)
    storage = Storage("0", torch.FloatStorage, 4)
    # os.system through REDUCE (pickled as posix.system on Linux), in the legacy layout.
    legacy_with_main_pickle(OUT / "hostile_os_system.pt", pickle.dumps({"model": Evil()}, protocol=2), [], [])
    # A global outside the allowed set, in the zip layout.
    craft_zip(OUT / "hostile_unknown_global.pt", {"model": {"w": collections.Counter("ab")}}, {})
    # A view that runs past its 4-element storage: offset 2 + (3 - 1) * 1 >= 4.
    craft_zip(OUT / "hostile_view_outside.pt", {"w": View(storage, 2, (3,), (1,))}, {"0": four})
    # A storage that claims 2^40 elements: in the zip's persistent id, and in a legacy count.
    huge = Storage("0", torch.FloatStorage, 2 ** 40)
    craft_zip(OUT / "hostile_huge_storage.pt", {"w": View(huge, 0, (2 ** 40,), (1,))}, {"0": four})
    buf = io.BytesIO()
    pickler = CraftingPickler(buf, protocol=2)
    pickler.legacy = True
    pickler.dump({"w": View(Storage("0", torch.FloatStorage, 4), 0, (4,), (1,))})
    legacy_with_main_pickle(OUT / "hostile_huge_storage_legacy.pt", buf.getvalue(), ["0"], [(2 ** 40, four)])
    # Truncated files: the zip cut in its members, the legacy file cut inside its last storage.
    data = (OUT / "views.pt").read_bytes()
    (OUT / "hostile_truncated.pt").write_bytes(data[: len(data) * 2 // 3])
    data = (OUT / "views_legacy.pt").read_bytes()
    (OUT / "hostile_truncated_legacy.pt").write_bytes(data[:-10])


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    # The legacy file (the authors' format) carries the Adam moments, the zip file only the
    # optimizer's param_groups, which keeps the zip (64-byte aligned members) small.
    checkpoint, state = occnet_checkpoint(adam_step=False)
    torch.save(checkpoint, OUT / "tiny_occnet.pt")
    checkpoint, _ = occnet_checkpoint(adam_step=True)
    torch.save(checkpoint, OUT / "tiny_occnet_legacy.pt", _use_new_zipfile_serialization=False)
    save_file({k: v.contiguous() for k, v in state.items()}, str(OUT / "tiny_state_dict.safetensors"),
              metadata={"generator": "tests/reference/make_torch_fixtures.py", "torch_version": torch.__version__})
    v = views()
    torch.save(v, OUT / "views.pt")
    torch.save(v, OUT / "views_legacy.pt", _use_new_zipfile_serialization=False)
    save_file({k: (t if t.dtype == torch.int64 else t.float()).contiguous().clone() for k, t in v.items()},
              str(OUT / "views.safetensors"))
    # nn.DataParallel's names: every one prefixed with "module.".
    torch.save({"module.fc.weight": torch.ones(2, 3), "module.bn.num_batches_tracked": torch.tensor(4)},
               OUT / "dataparallel.pt")
    resnet = resnet_tiny()
    torch.save(resnet, OUT / "resnet_tiny_fp16.pth")
    save_file({"encoder.features." + k: (t if t.dtype == torch.int64 else t.float()).contiguous()
               for k, t in resnet.items() if not k.startswith("fc.")}, str(OUT / "resnet_tiny_encoder.safetensors"))
    hostile()
    for f in sorted(OUT.iterdir()):
        print(f"{f.name}: {f.stat().st_size} bytes")


if __name__ == "__main__":
    main()
