"""What the test writers (write_bag.py, write_kitti.py) read of a lidvel dataset directory (SPEC §6),
with numpy and yaml alone: dataset.yaml, frames.csv and binary PCD files; quaternions."""
import os
import sys

import numpy as np
import yaml


def read_dataset(ds):
    """dataset.yaml (as a dict), T_B_L and T_B_C (4×4), and frames.csv as (frame, t0, t1, lidar, image)."""
    with open(os.path.join(ds, "dataset.yaml")) as f:
        info = yaml.safe_load(f)
    T_B_L = np.array(info["T_B_L"], dtype=float).reshape(4, 4)
    T_B_C = np.array(info["T_B_C"], dtype=float).reshape(4, 4)
    frames = []
    with open(os.path.join(ds, "frames.csv")) as f:
        next(f)
        for line in f:
            k, t0, t1, lidar, image = line.strip().split(",")
            frames.append((int(k), float(t0), float(t1), lidar, image))
    return info, T_B_L, T_B_C, frames


def read_pcd(path):
    """A binary PCD as a numpy structured array of its fields."""
    with open(path, "rb") as f:
        data = f.read()
    header = {}
    pos = 0
    while True:
        end = data.index(b"\n", pos)
        line = data[pos:end].decode()
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *vals = line.split()
        header[key] = vals
        if key == "DATA":
            break
    if header["DATA"][0] != "binary":
        sys.exit("%s: only binary PCD is supported here" % path)
    kinds = {("F", "4"): "<f4", ("F", "8"): "<f8", ("U", "1"): "u1", ("U", "2"): "<u2", ("U", "4"): "<u4", ("I", "4"): "<i4"}
    dtype = np.dtype([(n, kinds[(t, s)]) for n, t, s in zip(header["FIELDS"], header["TYPE"], header["SIZE"])])
    return np.frombuffer(data, dtype=dtype, count=int(header["POINTS"][0]), offset=pos)


def quat_to_rot(w, x, y, z):
    """The rotation matrix of a unit quaternion."""
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
