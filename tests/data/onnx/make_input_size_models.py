#!/usr/bin/python3
"""Builds the small ONNX models that test how cpsim takes the network input size
from a model's declared input shape (tests/heads/test_onnx_input_size.cc,
tests/reliability/test_bad_input.cc).

Run with Debian's python3 (python3-onnx, python3-numpy), no torch needed:
    /usr/bin/python3 tests/data/onnx/make_input_size_models.py
It writes, next to this script, models with the graph of make_probe_models.py
(AveragePool 4x4 then 1x1 convolutions to the 7 heads; hm and hm_hp are the sum
of the pooled channels, the other heads constants) and these declared input shapes:
    fixed_64x96.onnx      input 1x3x96x64 (N C H W): a fixed size, W 64 x H 96
    dynamic_hw.onnx       input Nx3xHx0: a named (dim_param) height and a width of 0
    input_4_channels.onnx input 1x4x64x64: refused (cpsim feeds 3 colour channels)
    input_side_100.onnx   input 1x3x100x100: refused (not a multiple of 32)
"""
import os

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

HERE = os.path.dirname(os.path.abspath(__file__))
HEADS = [("hm", 1), ("wh", 2), ("hps", 16), ("reg", 2), ("hm_hp", 8), ("hp_offset", 2), ("scale", 3)]


def build(name, input_dims, channels=3):
    nodes = [helper.make_node("AveragePool", ["input"], ["pooled"], name="pooled", kernel_shape=[4, 4],
                              strides=[4, 4])]
    inits, outputs = [], []
    for head, ch in HEADS:
        heat = head in ("hm", "hm_hp")
        w = np.ones((ch, channels, 1, 1)) if heat else np.zeros((ch, channels, 1, 1))
        b = np.zeros(ch) if heat else np.linspace(0.25, 0.25 * ch, ch)
        inits += [numpy_helper.from_array(w.astype(np.float32), head + "_w"),
                  numpy_helper.from_array(b.astype(np.float32), head + "_b")]
        nodes.append(helper.make_node("Conv", ["pooled", head + "_w", head + "_b"], [head], name=head,
                                      kernel_shape=[1, 1]))
        outputs.append(helper.make_tensor_value_info(head, TensorProto.FLOAT, [1, ch, "gh", "gw"]))
    inp = helper.make_tensor_value_info("input", TensorProto.FLOAT, input_dims)
    for d, v in zip(inp.type.tensor_type.shape.dim, input_dims):
        if v == 0:  # an explicit dim_value 0 (helper leaves a 0 unset)
            d.dim_value = 0
    graph = helper.make_graph(nodes, name, [inp], outputs, inits)
    model = helper.make_model(graph, producer_name="cpsim tests/data/onnx/make_input_size_models.py",
                              opset_imports=[helper.make_opsetid("", 11)])
    model.ir_version = 7
    onnx.checker.check_model(model)
    onnx.save(model, os.path.join(HERE, name + ".onnx"))


build("fixed_64x96", [1, 3, 96, 64])
build("dynamic_hw", ["N", 3, "H", 0])
build("input_4_channels", [1, 4, 64, 64], channels=4)
build("input_side_100", [1, 3, 100, 100])
