"""The worker processes a first run compiles its OpenCL programs in: the package names its own
interpreter, and that command compiles each program it is sent into the cache folder."""
import socket
import subprocess
import sys

import rayonet
from rayonet import _rayonet


def test_the_package_names_its_interpreter_as_the_build_worker():
    command = _rayonet._build_worker_command()
    assert command[0] == sys.executable


def test_the_worker_compiles_what_it_is_sent_into_the_cache_folder(tmp_path):
    device = next(d for d in rayonet.devices() if d["selected"])
    command = _rayonet._build_worker_command() + [str(device["index"]), str(tmp_path)]
    ours, theirs = socket.socketpair()
    worker = subprocess.Popen(command, stdin=theirs, stdout=theirs)
    theirs.close()
    with ours, ours.makefile("rwb") as channel:
        channel.write(b"selftest.cl\t\n")
        channel.flush()
        assert channel.readline() == b"ok\n"
        channel.write(b"no_such_kernel_file.cl\t\n")
        channel.flush()
        assert channel.readline() == b"failed\n"
    assert worker.wait(timeout=120) == 0
    assert len(list(tmp_path.glob("program-*.bin"))) == 1
