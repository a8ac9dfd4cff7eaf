"""Where the shipped ONNX models live: installed as package data, or ``models/`` in a checkout."""

from __future__ import annotations

import importlib.util
import os

from ronin_cli.errors import RoninError

SHIPPED_NAMES = ("resnet", "resnet_int8", "resnet_light", "resnet_light_int8", "lstm", "tcn", "ionet", "ridi",
                 "heading")
DEFAULT_MODEL = "resnet"
HEADING_MODEL = "heading"


def shipped_models_dir() -> str:
    spec = importlib.util.find_spec("ronin_cli.shipped_models")
    if spec is not None and spec.submodule_search_locations:
        return list(spec.submodule_search_locations)[0]
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "models")


def shipped_model_path(name: str) -> str | None:
    path = os.path.join(shipped_models_dir(), f"ronin_{name}.onnx")
    return path if os.path.exists(path) else None


def available_models() -> list[str]:
    return [n for n in SHIPPED_NAMES if shipped_model_path(n)]


def resolve_model(name_or_path: str) -> str:
    """A shipped model's name (``resnet``, ``lstm``, ``tcn``, ``ionet``, ``ridi``, ``heading``) or a
    path -> an ONNX path."""
    if os.path.exists(name_or_path) or name_or_path.endswith(".onnx"):
        return name_or_path
    path = shipped_model_path(name_or_path)
    if path is None:
        have = ", ".join(available_models()) or "none shipped yet"
        raise RoninError(f"unknown model '{name_or_path}'",
                         hint=f"Give a path to an .onnx file or a shipped model ({have})")
    return path


def model_labels(models: list[str]) -> list[str]:
    """Labels for a benchmark's columns: each model's file name, or where two share one (two
    ``ronin_resnet.onnx`` in different folders), the path as given, so no column hides another."""
    names = [os.path.basename(m) for m in models]
    return [m if names.count(n) > 1 else n for m, n in zip(models, names)]
