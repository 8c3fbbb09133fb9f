#!/usr/bin/python3
"""Validates an ONNX file from flowclas_export with the ONNX checker (Debian's python3-onnx).

    /usr/bin/python3 scripts/check_onnx.py model.onnx

Runs onnx.checker.check_model (full check, with shape inference) and prints the opset, the
inputs and outputs with their shapes, the node count by op and the size of the weights; exits
non-zero on any error.
"""
import collections
import sys

import onnx


def shape(value_info):
    return [d.dim_value for d in value_info.type.tensor_type.shape.dim]


def main(path):
    model = onnx.load(path)
    onnx.checker.check_model(model, full_check=True)
    graph = model.graph
    ops = collections.Counter(node.op_type for node in graph.node)
    weights = sum(len(t.raw_data) + 4 * len(t.float_data) + 8 * len(t.int64_data)
                  for t in graph.initializer)
    print(f"{path}: ONNX checker passed; opset {model.opset_import[0].version}, "
          f"{len(graph.node)} nodes, {weights} bytes of weights")
    for v in graph.input:
        print(f"  input  {v.name} {shape(v)}")
    for v in graph.output:
        print(f"  output {v.name} {shape(v)}")
    print("  ops: " + ", ".join(f"{op} {n}" for op, n in sorted(ops.items())))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
