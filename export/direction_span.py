"""Record in an exported model the walking-direction fusion it was measured best with.

    python -m ronin_export.direction_span models/ronin_resnet.onnx 10 [--mobile]

Writes ``ronin.direction_span_s`` (seconds; 0 = the network's own direction) into the model's
``metadata_props``, which the runtime uses when ``--direction-span`` is not given
(``ronin_cli.core.direction``; docs/methods.md; measured with ``benchmarks/direction_fusion_check.py``). The
graph is not touched. ``--mobile`` re-writes the ``.ort`` beside it from the updated file.
``ronin export --direction-span`` sets the same key at export.
"""

from __future__ import annotations

from ronin_cli.inference.metadata import PREFIX
from ronin_export.metadata import set_metadata, setting_cli

KEY = PREFIX + "direction_span_s"


def set_direction_span(path: str, span_s: float) -> None:
    """Set ``ronin.direction_span_s`` of the ONNX file ``path`` to ``span_s`` (validated with the
    rest of its metadata; the file is replaced atomically)."""
    set_metadata(path, KEY, f"{span_s:g}")


def main() -> None:
    setting_cli(__doc__, "span_s", KEY, set_direction_span)


if __name__ == "__main__":
    main()
