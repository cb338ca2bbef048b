#!/usr/bin/python3
"""Writes a simulated lidvel dataset directory (SPEC §6) of a rotating lidar as a KITTI raw drive,
with numpy alone (nothing of lidvel's code), the way the KITTI devkit's readme lays one out:

  OUT/2011_09_26/calib_cam_to_cam.txt, calib_velo_to_cam.txt, calib_imu_to_velo.txt
  OUT/2011_09_26/2011_09_26_drive_0001_sync/
      velodyne_points/data/NNNNNNNNNN.bin   float32 x y z reflectance, ring by ring (as KITTI's files)
      velodyne_points/timestamps_start.txt, timestamps.txt (scanner facing forward), timestamps_end.txt
      oxts/data/NNNNNNNNNN.txt              the 30 OXTS fields at the forward time, lat/lon from the
                                            inverse Mercator of the devkit's convertOxtsToPose
      oxts/timestamps.txt
      image_02/data/NNNNNNNNNN.png, image_02/timestamps.txt (the simulator's exposure, t0)
      label_02.txt                          KITTI tracking labels from gt/objects.csv at the forward time

The ego comes from gt/ego.csv (a 10 Hz survey-grade INS). Camera 2 is placed as KITTI's is: a
rectified frame rotated from camera 0 by R_rect_00 and shifted along x by the baseline in P_rect_02,
so every transform of the reader is exercised. Prints the drive directory.
"""
import argparse
import datetime
import os
import sys
import shutil

import numpy as np
import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lidvel_dataset import quat_to_rot, read_dataset, read_pcd  # noqa: E402

EARTH_RADIUS = 6378137.0
LAT0, LON0, ALT0 = 49.011, 8.42, 112.0
EPOCH = datetime.datetime(2011, 9, 26, 13, 0, 0, tzinfo=datetime.timezone.utc)
BASELINE_M = 0.06          # camera 0 sits this far to the right of camera 2 (KITTI: ≈ 6 cm)
RECT_RPY = (0.004, -0.003, 0.002)   # a small rectifying rotation


def rpy_to_rot(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def rot_to_rpy(R):
    return np.arctan2(R[2, 1], R[2, 2]), -np.arcsin(np.clip(R[2, 0], -1, 1)), np.arctan2(R[1, 0], R[0, 0])


def log_so3(R):
    c = np.clip((np.trace(R) - 1) / 2, -1, 1)
    a = np.arccos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return v / 2 if a < 1e-9 else v * a / (2 * np.sin(a))


def stamp(t_s):
    ns = int(round(t_s * 1e9))
    d = EPOCH + datetime.timedelta(seconds=ns // 1000000000)
    return d.strftime("%Y-%m-%d %H:%M:%S") + ".%09d" % (ns % 1000000000)


def pose(T_rows, t):
    """T_W_B at t from rows (t, x, y, z, qw, qx, qy, qz), linear in position, nearest-sample rotation
    corrected by the relative rotation (exact for the simulator's constant-rate yaw)."""
    ts = T_rows[:, 0]
    i = int(np.clip(np.searchsorted(ts, t) - 1, 0, len(ts) - 2))
    s = (t - ts[i]) / (ts[i + 1] - ts[i])
    Ra, Rb = quat_to_rot(*T_rows[i, 4:8]), quat_to_rot(*T_rows[i + 1, 4:8])
    w = log_so3(Ra.T @ Rb) * s
    a = np.linalg.norm(w)
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    dR = np.eye(3) + (np.sin(a) / a * K + (1 - np.cos(a)) / a ** 2 * K @ K if a > 1e-12 else K)
    T = np.eye(4)
    T[:3, :3] = Ra @ dR
    T[:3, 3] = (1 - s) * T_rows[i, 1:4] + s * T_rows[i + 1, 1:4]
    return T


def inv(T):
    R, t = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ t
    return out


def calib_rt(path, T, extra=""):
    with open(path, "w") as f:
        f.write("calib_time: 15-Mar-2012 11:37:16\n")
        f.write("R: " + " ".join("%.9e" % x for x in T[:3, :3].ravel()) + "\n")
        f.write("T: " + " ".join("%.9e" % x for x in T[:3, 3]) + "\n" + extra)


def oxts_line(T, v_body, w_body, scale):
    mx, my = T[0, 3], T[1, 3]
    lon = mx * 180.0 / (scale * np.pi * EARTH_RADIUS)
    lat = 360.0 / np.pi * np.arctan(np.exp(my / (scale * EARTH_RADIUS))) - 90.0
    roll, pitch, yaw = rot_to_rpy(T[:3, :3])
    vals = [lat, lon, T[2, 3], roll, pitch, yaw, 0.0, 0.0, v_body[0], v_body[1], v_body[2]]
    vals += [0.0] * 9 + [w_body[0], w_body[1], w_body[2], 0.1, 0.05]
    return " ".join("%.12f" % x for x in vals) + " 4 10 4 4 0\n"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dataset")
    ap.add_argument("out")
    ap.add_argument("--min-label-points", type=int, default=10)
    a = ap.parse_args()
    ds = a.dataset
    info, T_B_L, T_B_C, frames = read_dataset(ds)
    cam = info.get("camera")
    ego = np.loadtxt(os.path.join(ds, "gt", "ego.csv"), delimiter=",", skiprows=1, ndmin=2)
    objs = np.genfromtxt(os.path.join(ds, "gt", "objects.csv"), delimiter=",", names=True, dtype=None, encoding=None)

    date = os.path.join(a.out, "2011_09_26")
    drive = os.path.join(date, "2011_09_26_drive_0001_sync")
    for sub in ("velodyne_points/data", "oxts/data", "image_02/data"):
        os.makedirs(os.path.join(drive, sub), exist_ok=True)

    # Calibration: B is the OXTS unit; velodyne = lidar; camera 2 = the simulated camera.
    calib_rt(os.path.join(date, "calib_imu_to_velo.txt"), inv(T_B_L))
    T_c2_velo = inv(T_B_C) @ T_B_L
    R_rect = rpy_to_rot(*RECT_RPY)
    T_rect0_c2 = np.eye(4)
    T_rect0_c2[0, 3] = -BASELINE_M            # X_c2 = X_rect0 + t2 with t2 = (BASELINE_M, 0, 0)
    T_rect0_velo = T_rect0_c2 @ T_c2_velo
    R4 = np.eye(4)
    R4[:3, :3] = R_rect
    T_cam0_velo = inv(R4) @ T_rect0_velo
    calib_rt(os.path.join(date, "calib_velo_to_cam.txt"), T_cam0_velo, "delta_f: 0 0\ndelta_c: 0 0\n")
    if cam:
        fx, fy, cx, cy = cam["fx"], cam["fy"], cam["cx"], cam["cy"]
        P2 = np.array([[fx, 0, cx, fx * BASELINE_M], [0, fy, cy, 0], [0, 0, 1, 0]])
        with open(os.path.join(date, "calib_cam_to_cam.txt"), "w") as f:
            f.write("calib_time: 09-Jan-2012 13:57:47\ncorner_dist: 9.950000e-02\n")
            f.write("S_00: 1.392000e+03 5.120000e+02\n")
            f.write("R_rect_00: " + " ".join("%.9e" % x for x in R_rect.ravel()) + "\n")
            f.write("P_rect_00: %.6e 0 %.6e 0 0 %.6e %.6e 0 0 0 1 0\n" % (fx, cx, fy, cy))
            f.write("S_rect_02: %d %d\n" % (cam["width"], cam["height"]))
            f.write("R_rect_02: 1 0 0 0 1 0 0 0 1\n")
            f.write("P_rect_02: " + " ".join("%.9e" % x for x in P2.ravel()) + "\n")

    scale = np.cos(LAT0 * np.pi / 180.0)
    M0 = np.array([scale * LON0 * np.pi * EARTH_RADIUS / 180.0, scale * EARTH_RADIUS * np.log(np.tan((90.0 + LAT0) * np.pi / 360.0)), ALT0])
    starts, fwds, ends, oxts_times, image_times, labels = [], [], [], [], [], []
    for n, (k, t0, t1, lidar, image) in enumerate(frames):
        pts = read_pcd(os.path.join(ds, lidar))
        order = np.lexsort((pts["t"], pts["line"]))     # ring by ring, each in firing order
        arr = np.zeros(len(pts), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("r", "<f4")])
        arr["x"], arr["y"], arr["z"] = pts["x"][order], pts["y"][order], pts["z"][order]
        arr["r"] = np.clip(pts["intensity"][order] / 255.0, 0, 1)
        arr.tofile(os.path.join(drive, "velodyne_points", "data", "%010d.bin" % n))
        tf = 0.5 * (t0 + t1)
        starts.append(stamp(t0))
        fwds.append(stamp(tf))
        ends.append(stamp(t1))
        # OXTS at the forward time: the pose in the Mercator world, body-frame velocities.
        T = pose(ego, tf)
        Tm = T.copy()
        Tm[:3, 3] += M0
        h = 1e-3
        Ta, Tb = pose(ego, tf - h), pose(ego, tf + h)
        v_body = T[:3, :3].T @ (Tb[:3, 3] - Ta[:3, 3]) / (2 * h)
        w_body = log_so3(Ta[:3, :3].T @ Tb[:3, :3]) / (2 * h)
        with open(os.path.join(drive, "oxts", "data", "%010d.txt" % n), "w") as f:
            f.write(oxts_line(Tm, v_body, w_body, scale))
        oxts_times.append(stamp(tf))
        if image:
            shutil.copyfile(os.path.join(ds, image), os.path.join(drive, "image_02", "data", "%010d.png" % n))
            image_times.append(stamp(t0))
        # Labels: every object with enough points in this frame, at the forward time.
        lab = np.fromfile(os.path.join(ds, "gt", "labels", "%06d.bin" % k), dtype="<i4")
        ids, counts = np.unique(lab[lab > 0], return_counts=True)
        T_rect0_W = T_rect0_velo @ inv(T_B_L) @ inv(T)
        for oid, c in zip(ids, counts):
            if c < a.min_label_points:
                continue
            rows = objs[objs["id"] == oid]
            j = int(np.argmin(np.abs(rows["t"] - tf)))
            r = rows[j]
            dt = tf - r["t"]
            bottom = np.array([r["x"] + dt * r["vx"], r["y"] + dt * r["vy"], r["z"] + dt * r["vz"], 1.0])
            yaw = r["yaw"] + dt * r["yaw_rate"]
            loc = (T_rect0_W @ bottom)[:3]
            d = T_rect0_W[:3, :3] @ np.array([np.cos(yaw), np.sin(yaw), 0.0])
            ry = np.arctan2(-d[2], d[0])
            box2d = [0, 0, 0, 0]
            if cam:
                corners = []
                along = np.array([np.cos(ry), 0, -np.sin(ry)])
                across = np.array([np.sin(ry), 0, np.cos(ry)])
                for sx in (-0.5, 0.5):
                    for sy in (-0.5, 0.5):
                        for hz in (0.0, 1.0):
                            corners.append(loc + sx * r["l"] * along + sy * r["w"] * across - np.array([0, hz * r["h"], 0]))
                X = np.array(corners)
                if np.all(X[:, 2] > 0.5):
                    uvw = (P2 @ np.c_[X, np.ones(8)].T).T
                    u, v = uvw[:, 0] / uvw[:, 2], uvw[:, 1] / uvw[:, 2]
                    x1, x2 = np.clip([u.min(), u.max()], 0, cam["width"] - 1)
                    y1, y2 = np.clip([v.min(), v.max()], 0, cam["height"] - 1)
                    if x2 > x1 and y2 > y1:
                        box2d = [x1, y1, x2, y2]
            cls = {"car": "Car", "truck": "Truck", "cyclist": "Cyclist", "pedestrian": "Pedestrian"}[r["class"]]
            labels.append("%d %d %s 0 0 %.6f %.2f %.2f %.2f %.2f %.6f %.6f %.6f %.6f %.6f %.6f %.6f\n" % (
                n, oid, cls, -10.0, box2d[0], box2d[1], box2d[2], box2d[3], r["h"], r["w"], r["l"], loc[0], loc[1], loc[2], ry))
        if n == 0:
            labels.append("0 -1 DontCare -1 -1 -10 100 100 120 120 -1000 -1000 -1000 -1000 -1000 -1000 -10\n")
    vp = os.path.join(drive, "velodyne_points")
    for name, lines in (("timestamps_start.txt", starts), ("timestamps.txt", fwds), ("timestamps_end.txt", ends)):
        with open(os.path.join(vp, name), "w") as f:
            f.write("\n".join(lines) + "\n")
    with open(os.path.join(drive, "oxts", "timestamps.txt"), "w") as f:
        f.write("\n".join(oxts_times) + "\n")
    if image_times:
        with open(os.path.join(drive, "image_02", "timestamps.txt"), "w") as f:
            f.write("\n".join(image_times) + "\n")
    else:
        shutil.rmtree(os.path.join(drive, "image_02"))
    with open(os.path.join(drive, "label_02.txt"), "w") as f:
        f.writelines(labels)
    print(drive)


if __name__ == "__main__":
    main()
