"""Move an exported device-heading model between ``device_heading`` and ``device_heading_flip``.

    python -m ronin_export.heading_frame models/ronin_resnet.onnx device_heading_flip [--mobile]

The two frames feed a network the same windows except where the phone lies face down (a window's
mean ``x^2 + y^2`` over ``core.input_frames.FACE_DOWN_ABOVE``, tilt over 120 deg), where the plain device
heading is noise and the flipped one is used; a network trained in one runs in the other unchanged
everywhere else (docs/methods.md). Writes ``ronin.frame`` into the model's
``metadata_props``; the graph is not touched. ``--mobile`` re-writes the ``.ort`` beside it.
"""

from __future__ import annotations

import argparse

from ronin_cli.core.input_frames import HEADING_FRAMES
from ronin_cli.errors import ExportError
from ronin_cli.inference.metadata import PREFIX
from ronin_export.metadata import set_metadata

KEY = PREFIX + "frame"


def set_heading_frame(path: str, frame: str) -> None:
    """Set ``ronin.frame`` of the device-heading model ``path`` to ``frame`` (one of the two)."""
    if frame not in HEADING_FRAMES:
        raise ExportError(f"frame must be one of {', '.join(HEADING_FRAMES)}, got {frame!r}", path=path)
    import onnx
    from google.protobuf.message import DecodeError

    try:
        current = {p.key: p.value for p in onnx.load(path, load_external_data=False).metadata_props}.get(KEY)
    except (OSError, DecodeError):   # a missing or broken file: set_metadata says which
        current = None
    if current is not None and current not in HEADING_FRAMES:
        raise ExportError(f"is a {current!r} model: only a device-heading model can change frame", path=path)
    set_metadata(path, KEY, frame)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("model")
    parser.add_argument("frame", choices=HEADING_FRAMES)
    parser.add_argument("--mobile", action="store_true")
    args = parser.parse_args()
    try:
        set_heading_frame(args.model, args.frame)
    except ExportError as exc:
        raise SystemExit(f"error: {exc}") from None
    print(f"{args.model}: {KEY} = {args.frame}")
    if args.mobile:
        from ronin_export.quantize import convert_to_ort

        print(f"{convert_to_ort(args.model)}: onnxruntime-mobile (ORT format)")


if __name__ == "__main__":
    main()
