"""Record in an exported model the step-counting speed floor it was measured with.

    python -m ronin_export.speed_floor models/ronin_resnet.onnx 0.75 [--mobile]

Writes ``ronin.speed_floor`` (a fraction of the step speed; 0 = off) into the model's
``metadata_props``, which the runtime uses when ``--speed-floor`` is not given
(``ronin_cli.core.speed_floor``; ``models/notes/speed_floor.md``). The graph is not touched.
``--mobile`` re-writes the ``.ort`` beside it from the updated file.
"""

from __future__ import annotations

import argparse

from ronin_cli.errors import ExportError
from ronin_cli.inference.metadata import PREFIX
from ronin_export.direction_span import set_prop

KEY = PREFIX + "speed_floor"


def set_speed_floor(path: str, ratio: float) -> None:
    """Set ``ronin.speed_floor`` of the ONNX file ``path`` to ``ratio`` (validated; atomic)."""
    set_prop(path, KEY, f"{ratio:g}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("model")
    parser.add_argument("ratio", type=float)
    parser.add_argument("--mobile", action="store_true")
    args = parser.parse_args()
    try:
        set_speed_floor(args.model, args.ratio)
    except ExportError as exc:
        raise SystemExit(f"error: {exc}") from None
    print(f"{args.model}: {KEY} = {args.ratio:g}")
    if args.mobile:
        from ronin_export.quantize import convert_to_ort

        print(f"{convert_to_ort(args.model)}: onnxruntime-mobile (ORT format)")


if __name__ == "__main__":
    main()
