#!/usr/bin/python3
"""Builds tiny ONNX graphs with YOLO-shaped outputs for the onnx detector's tests (SPEC §5).

No trained weights can be downloaded here, so the graph computes a fixed table of raw
predictions, plus one objectness that follows the image's mean brightness (so a test can tell
that the network really ran on the letterboxed input):

  images [1, 3, H, W] -> GlobalAveragePool -> Flatten [1, 3] -> MatMul W [3, N*K] -> Add B -> Reshape

Usage: make_tiny_yolo.py OUT.onnx {yolov5|yolov8|bad} [input_size]
Candidates (network pixels of a 640x640 input), classes (pedestrian, cyclist, car):
  A car      (320, 300, 100, 60)  objectness 0.9, class 0.95 -> 0.855
  B car      (325, 302, 100, 60)  objectness 0.8, class 0.90 -> 0.72, suppressed by A
  C person   (330, 300,  40, 80)  objectness 0.9, class 0.90 -> 0.81, kept (other class)
  D car      (100, 250,  50, 30)  objectness -0.2 + mean input, class 0.90
  E cyclist  (500, 350,  50, 50)  objectness 0.2, class 0.50 -> 0.10, below threshold
"""
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

ROWS = [
    # cx, cy, w, h, obj, ped, cyc, car
    [320, 300, 100, 60, 0.9, 0.01, 0.02, 0.95],
    [325, 302, 100, 60, 0.8, 0.01, 0.02, 0.90],
    [330, 300, 40, 80, 0.9, 0.90, 0.05, 0.03],
    [100, 250, 50, 30, -0.2, 0.01, 0.01, 0.90],
    [500, 350, 50, 50, 0.2, 0.10, 0.50, 0.10],
]
BRIGHT_ROW, OBJ_COL = 3, 4


def main():
    out_path, layout = sys.argv[1], sys.argv[2]
    size = int(sys.argv[3]) if len(sys.argv) > 3 else 640
    # Padded with empty candidates, so that candidates outnumber values as in a real head (the
    # decoder tells the layouts apart by that).
    table = np.zeros((16, 8), dtype=np.float32)
    table[: len(ROWS)] = np.array(ROWS, dtype=np.float32)
    if layout == "yolov8":
        # No objectness: class score = objectness x class, as a v8 head would give.
        table = np.concatenate([table[:, :4], table[:, 4:5] * table[:, 5:]], axis=1)
    n, k = table.shape
    weight = np.zeros((3, n * k), dtype=np.float32)
    if layout == "yolov5":
        weight[:, BRIGHT_ROW * k + OBJ_COL] = 1.0 / 3.0
    if layout == "yolov8":
        flat = table.T.reshape(-1)        # [K, N]
        shape = [1, k, n]
    elif layout == "yolov5":
        flat = table.reshape(-1)
        shape = [1, n, k]
    else:                                  # "bad": a 2-D output no YOLO head has
        flat = table.reshape(-1)
        shape = [1, n * k]
    nodes = [
        helper.make_node("GlobalAveragePool", ["images"], ["pooled"]),
        helper.make_node("Flatten", ["pooled"], ["flat"], axis=1),
        helper.make_node("MatMul", ["flat", "W"], ["mixed"]),
        helper.make_node("Add", ["mixed", "B"], ["raw"]),
        helper.make_node("Reshape", ["raw", "shape"], ["output0"]),
    ]
    inits = [
        numpy_helper.from_array(weight, "W"),
        numpy_helper.from_array(flat.astype(np.float32).reshape(1, -1), "B"),
        numpy_helper.from_array(np.array(shape, dtype=np.int64), "shape"),
    ]
    graph = helper.make_graph(
        nodes, "tiny_yolo",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, size, size])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, shape)], inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 11)], producer_name="lidvel-tests")
    model.ir_version = 6
    onnx.checker.check_model(model)
    onnx.save(model, out_path)


if __name__ == "__main__":
    main()
