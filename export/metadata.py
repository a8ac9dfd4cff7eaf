"""Edit the ``ronin.*`` metadata of an exported ONNX model without touching its graph."""

from __future__ import annotations

import argparse
import os
import tempfile

from ronin_cli.errors import ExportError
from ronin_cli.inference.metadata import ModelMetadata


def set_metadata(path: str, key: str, value: str) -> None:
    """Set the metadata prop ``key`` of the ONNX file ``path`` to ``value``, validated with the rest
    of its ``ronin.*`` metadata; the graph is untouched and the file replaced atomically."""
    import onnx
    from google.protobuf.message import DecodeError

    from ronin_export.onnx_export import _publish

    if not os.path.isfile(path):
        raise ExportError("file not found", path=path)
    try:
        model = onnx.load(path)
    except DecodeError:
        raise ExportError("not an ONNX model (it does not parse)", path=path) from None
    props = {p.key: p.value for p in model.metadata_props}
    props[key] = value
    try:
        ModelMetadata.from_props(props)
    except ValueError as exc:
        raise ExportError(f"cannot set {key}: {exc}", path=path) from None
    del model.metadata_props[:]
    for key, value in props.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    handle, tmp = tempfile.mkstemp(suffix=".onnx", dir=os.path.dirname(os.path.abspath(path)))
    os.close(handle)
    try:
        onnx.save(model, tmp)
        _publish(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def setting_cli(doc: str, value_name: str, key: str, setter) -> None:
    """``python -m ronin_export.<module> MODEL VALUE [--mobile]``: ``setter(MODEL, VALUE)``, then the ``.ort``."""
    parser = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("model")
    parser.add_argument(value_name, type=float)
    parser.add_argument("--mobile", action="store_true")
    args = parser.parse_args()
    value = getattr(args, value_name)
    try:
        setter(args.model, value)
    except ExportError as exc:
        raise SystemExit(f"error: {exc}") from None
    print(f"{args.model}: {key} = {value:g}")
    if args.mobile:
        from ronin_export.quantize import convert_to_ort

        print(f"{convert_to_ort(args.model)}: onnxruntime-mobile (ORT format)")
