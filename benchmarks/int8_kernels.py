"""Do this CPU's int8 kernels compute what the int8 model means? Per quantised tensor, on real windows.

    python benchmarks/int8_kernels.py --model models/ronin_resnet_light_int8.onnx \
        --root OXIOD_DIR --list OXIOD_DIR/splits/train.txt [--windows 200]

onnxruntime runs the QDQ model twice: with its integer kernels (the fused graph) and as the
reference, every op in fp32 between explicit Quantize / Dequantize, the same on every CPU
(``ronin_export.quantize.kernel_differences``). Prints, per uint8 tensor in graph order, the share
of its values that differ and the largest difference in quantisation steps. Exact kernels differ
by rounding only: a share of 1e-6 to 1e-2 at one or a few steps, growing slowly with depth. A
kernel that saturates shows tens of steps from the first layer it runs (x86 without VNNI and full
8-bit weights: 35 steps at the first residual block of the light ResNet).
"""

from __future__ import annotations

import argparse
import os

from ronin_cli.golden import int8_kernel_path
from ronin_cli.io.sequence_list import read_list
from ronin_export.quantize import calibration_windows, kernel_differences


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", required=True, help="an int8 (QDQ) .onnx model")
    parser.add_argument("--root", required=True, help="dataset folder (OxIOD)")
    parser.add_argument("--list", required=True, help="list of the sequences to draw windows from")
    parser.add_argument("--windows", type=int, default=200, help="windows drawn (default 200)")
    args = parser.parse_args()
    names = read_list(args.list)
    windows = calibration_windows(args.model, args.root, names, args.windows, seed=1)
    print(f"{os.path.basename(args.model)} on {windows.shape[0]} windows; CPU: {int8_kernel_path()}")
    for diff in kernel_differences(args.model, windows):
        print(f"  {diff.name[:64]:<64} {100 * diff.differing_fraction:8.4f} % differ, max {diff.max_steps:3d} steps")


if __name__ == "__main__":
    main()
