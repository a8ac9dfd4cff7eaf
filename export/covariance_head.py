"""A velocity model's covariance head in its ONNX file: a second output beside the velocity.

The head reads the network's last hidden layer (the input of the final ``Gemm`` that makes the
velocity) and gives the per-window log-variance of each velocity component in the model's output
frame, ``velocity_log_var`` (B, 2), (m/s)^2 on a log scale: a diagonal Gaussian around the
velocity. Grafting it leaves every node of the velocity path as it was, so the velocity output is
the same bits. The metadata key ``ronin.covariance`` (``log_var``) says the model has it; a model
without the key has no covariance and the runtime says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

COVARIANCE_OUTPUT = "velocity_log_var"


@dataclass(frozen=True)
class CovarianceHead:
    """``log_var = W2 relu(W1 h + b1) + b2`` on the (D,) hidden activation ``h``: W1 (H, D),
    b1 (H,), W2 (2, H), b2 (2,) (``Gemm`` with ``transB``, as torch's Linear stores them)."""

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray


def hidden_tensor(model) -> str:
    """Name of the activation the velocity's last ``Gemm`` reads (the last hidden layer)."""
    output = model.graph.output[0].name
    for node in model.graph.node:
        if output in node.output:
            if node.op_type != "Gemm":
                raise ValueError(f"the velocity comes from a {node.op_type} node, not a Gemm: no hidden layer to read")
            return node.input[0]
    raise ValueError(f"no node makes the output {output!r}")


def with_hidden_output(model_path: str) -> tuple[bytes, str]:
    """The model serialised with its last hidden activation as a second output, and its name."""
    import onnx

    model = onnx.load(model_path)
    name = hidden_tensor(model)
    model.graph.output.append(onnx.helper.make_empty_tensor_value_info(name))
    return model.SerializeToString(), name


def graft_covariance_head(model_path: str, head: CovarianceHead, out_path: str, note: str = "") -> None:
    """Write ``model_path`` with ``head`` as the output ``velocity_log_var`` and the metadata
    ``ronin.covariance = log_var`` (``note``: how the head was fitted, ``ronin.covariance_fit``)."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    model = onnx.load(model_path)
    if any(o.name == COVARIANCE_OUTPUT for o in model.graph.output):   # refitted: the old head goes
        keep = [n for n in model.graph.node if not n.name.startswith("covariance_head/")]
        del model.graph.node[:]
        model.graph.node.extend(keep)
        inits = [i for i in model.graph.initializer if not i.name.startswith("covariance_head/")]
        del model.graph.initializer[:]
        model.graph.initializer.extend(inits)
        outputs = [o for o in model.graph.output if o.name != COVARIANCE_OUTPUT]
        del model.graph.output[:]
        model.graph.output.extend(outputs)
    hidden = hidden_tensor(model)
    weights = {"w1": head.w1, "b1": head.b1, "w2": head.w2, "b2": head.b2}
    for key, value in weights.items():
        model.graph.initializer.append(numpy_helper.from_array(np.asarray(value, dtype=np.float32),
                                                               f"covariance_head/{key}"))
    model.graph.node.extend([
        helper.make_node("Gemm", [hidden, "covariance_head/w1", "covariance_head/b1"], ["covariance_head/z1"],
                         name="covariance_head/gemm1", transB=1),
        helper.make_node("Relu", ["covariance_head/z1"], ["covariance_head/h1"], name="covariance_head/relu"),
        helper.make_node("Gemm", ["covariance_head/h1", "covariance_head/w2", "covariance_head/b2"],
                         [COVARIANCE_OUTPUT], name="covariance_head/gemm2", transB=1),
    ])
    batch = model.graph.output[0].type.tensor_type.shape.dim[0]
    out = helper.make_tensor_value_info(COVARIANCE_OUTPUT, TensorProto.FLOAT, [None, 2])
    out.type.tensor_type.shape.dim[0].CopyFrom(batch)
    model.graph.output.append(out)
    props = {p.key: p.value for p in model.metadata_props}
    props["ronin.covariance"] = "log_var"
    if note:
        props["ronin.covariance_fit"] = note
    del model.metadata_props[:]
    for key, value in props.items():
        model.metadata_props.add(key=key, value=value)
    onnx.checker.check_model(model, full_check=True)
    onnx.save(model, out_path)
