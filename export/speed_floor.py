"""Record in an exported model the step-counting speed floor it was measured with.

    python -m ronin_export.speed_floor models/ronin_resnet.onnx 0.75 [--mobile]

Writes ``ronin.speed_floor`` (a fraction of the step speed; 0 = off) into the model's
``metadata_props``, which the runtime uses when ``--speed-floor`` is not given
(``ronin_cli.core.speed_floor``; docs/methods.md). The graph is not touched.
``--mobile`` re-writes the ``.ort`` beside it from the updated file.
"""

from __future__ import annotations

from ronin_cli.inference.metadata import PREFIX
from ronin_export.metadata import set_metadata, setting_cli

KEY = PREFIX + "speed_floor"


def set_speed_floor(path: str, ratio: float) -> None:
    """Set ``ronin.speed_floor`` of the ONNX file ``path`` to ``ratio`` (validated; atomic)."""
    set_metadata(path, KEY, f"{ratio:g}")


def main() -> None:
    setting_cli(__doc__, "ratio", KEY, set_speed_floor)


if __name__ == "__main__":
    main()
