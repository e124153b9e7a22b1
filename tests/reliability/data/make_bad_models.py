#!/usr/bin/python3
"""Builds the malformed ONNX models of tests/reliability/test_bad_input.cc.

Run with Debian's python3 (python3-onnx, python3-numpy):
    /usr/bin/python3 tests/reliability/data/make_bad_models.py
Each is a valid ONNX file whose outputs are NOT usable CenterPose heads, so cpsim
must refuse it with one line naming the model:
    three_outputs.onnx   only hm, wh, hps (4 heads missing)
    hps_15.onnx          all 7 heads, but hps has 15 channels instead of 16
    nan_heads.onnx       all 7 heads with the right shapes, every value NaN (0/0)
Shapes follow tests/data/onnx/make_probe_models.py: input (1, 3, H, W), heads at H/4 x W/4.
"""
import os

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

HERE = os.path.dirname(os.path.abspath(__file__))
HEADS = [("hm", 1), ("wh", 2), ("hps", 16), ("reg", 2), ("hm_hp", 8), ("hp_offset", 2), ("scale", 3)]


def build(heads, nan=False):
    nodes = [helper.make_node("AveragePool", ["input"], ["pooled"], name="pooled", kernel_shape=[4, 4],
                              strides=[4, 4])]
    inits = []
    outputs = []
    for name, ch in heads:
        w = numpy_helper.from_array(np.zeros((ch, 3, 1, 1), np.float32), name + "_w")
        b = numpy_helper.from_array(np.full((ch,), 0.5, np.float32), name + "_b")
        inits += [w, b]
        conv_out = name + "_conv" if nan else name
        nodes.append(helper.make_node("Conv", ["pooled", name + "_w", name + "_b"], [conv_out], name=conv_out,
                                      kernel_shape=[1, 1]))
        if nan:
            # (x - x) / (x - x) = 0 / 0 = NaN everywhere.
            nodes.append(helper.make_node("Sub", [conv_out, conv_out], [name + "_zero"], name=name + "_zero"))
            nodes.append(helper.make_node("Div", [name + "_zero", name + "_zero"], [name], name=name))
        outputs.append(helper.make_tensor_value_info(name, TensorProto.FLOAT, [1, ch, "gh", "gw"]))
    graph = helper.make_graph(nodes, "bad_heads",
                              [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, "H", "W"])],
                              outputs, inits)
    model = helper.make_model(graph, producer_name="cpsim tests/reliability/data/make_bad_models.py",
                              opset_imports=[helper.make_opsetid("", 11)])
    model.ir_version = 6
    onnx.checker.check_model(model)
    return model


if __name__ == "__main__":
    onnx.save(build(HEADS[:3]), os.path.join(HERE, "three_outputs.onnx"))
    onnx.save(build([(n, 15 if n == "hps" else c) for n, c in HEADS]), os.path.join(HERE, "hps_15.onnx"))
    onnx.save(build(HEADS, nan=True), os.path.join(HERE, "nan_heads.onnx"))
