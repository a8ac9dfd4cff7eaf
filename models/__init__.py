"""Shipped ONNX models (installed as ``ronin_cli.shipped_models``) and their model cards."""
