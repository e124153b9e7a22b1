#!/usr/bin/python3
"""Builds the small ONNX "probe" models used by tests/heads/test_onnx.cc.

Run with Debian's python3 (python3-onnx, python3-numpy), no torch needed:
    /usr/bin/python3 tests/data/onnx/make_probe_models.py
It writes, next to this script:
    letterbox_probe.onnx            outputs named hm, wh, hps, reg, hm_hp, hp_offset, scale
    letterbox_probe_positional.onnx the same graph with outputs out0..out6 (matched by position)

The graph is a CenterPose-shaped network whose heads are simple functions of
the normalised input, so a test can predict every output by hand:
    pooled    = AveragePool(input, 4x4, stride 4)            (1, 3, H/4, W/4): one value per grid cell
    hm        = sum of the 3 pooled channels (a logit: the sigmoid is applied by cpsim)
    hm_hp[j]  = the same sum, for all 8 vertex channels
    scale     = pooled itself (B, G, R normalised values: tests the BGR order, mean and std)
    wh        = constant (12, 20); reg = constant (0.25, 0.5); hp_offset = constant (0.5, 0.25)
    hps[2j], hps[2j+1] = constant (j - 3.5, 2 (j % 2) - 1)
Input height and width are symbolic (any multiple of 32).
"""
import os

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

HERE = os.path.dirname(os.path.abspath(__file__))


def const_conv(name, out, channels, weight, bias):
    w = numpy_helper.from_array(np.asarray(weight, np.float32).reshape(channels, 3, 1, 1), name + "_w")
    b = numpy_helper.from_array(np.asarray(bias, np.float32).reshape(channels), name + "_b")
    node = helper.make_node("Conv", ["pooled", name + "_w", name + "_b"], [out], name=out, kernel_shape=[1, 1])
    return node, [w, b]


def build(output_names):
    names = dict(zip(["hm", "wh", "hps", "reg", "hm_hp", "hp_offset", "scale"], output_names))
    nodes = [helper.make_node("AveragePool", ["input"], ["pooled"], name="pooled", kernel_shape=[4, 4],
                              strides=[4, 4])]
    inits = []
    specs = {
        "hm": (1, np.ones((1, 3)), [0.0]),
        "wh": (2, np.zeros((2, 3)), [12.0, 20.0]),
        "hps": (16, np.zeros((16, 3)), [v for j in range(8) for v in (j - 3.5, 2 * (j % 2) - 1.0)]),
        "reg": (2, np.zeros((2, 3)), [0.25, 0.5]),
        "hm_hp": (8, np.ones((8, 3)), [0.0] * 8),
        "hp_offset": (2, np.zeros((2, 3)), [0.5, 0.25]),
        "scale": (3, np.eye(3), [0.0, 0.0, 0.0]),
    }
    outputs = []
    for head in ["hm", "wh", "hps", "reg", "hm_hp", "hp_offset", "scale"]:
        ch, w, b = specs[head]
        node, init = const_conv(head, names[head], ch, w, b)
        nodes.append(node)
        inits += init
        outputs.append(helper.make_tensor_value_info(names[head], TensorProto.FLOAT, [1, ch, "gh", "gw"]))
    graph = helper.make_graph(
        nodes, "letterbox_probe",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, "H", "W"])], outputs, inits)
    model = helper.make_model(graph, producer_name="cpsim tests/data/onnx/make_probe_models.py",
                              opset_imports=[helper.make_opsetid("", 11)])
    model.ir_version = 6
    onnx.checker.check_model(model)
    return model


if __name__ == "__main__":
    heads = ["hm", "wh", "hps", "reg", "hm_hp", "hp_offset", "scale"]
    onnx.save(build(heads), os.path.join(HERE, "letterbox_probe.onnx"))
    onnx.save(build(["out%d" % i for i in range(7)]), os.path.join(HERE, "letterbox_probe_positional.onnx"))
