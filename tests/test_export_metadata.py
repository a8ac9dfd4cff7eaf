"""``ronin.training_data``'s default names each training source by its folder and list, never the
machine's own paths."""

import pytest


def _lists(tmp_path):
    dense = tmp_path / "deep" / "oxiod"
    dense.mkdir(parents=True)
    (dense / "train.txt").write_text("walk_a\nwalk_b\n# a comment\n\n")
    mixed = tmp_path / "sim"
    mixed.mkdir()
    (mixed / "train.txt").write_text("sim_1\n")
    sparse = tmp_path / "ilc"
    sparse.mkdir()
    (sparse / "all.txt").write_text("t1\nt2\nt3\n")
    return (f'data.root="{dense}"', f'data.train_list="{dense / "train.txt"}"', f'data.mix_root="{mixed}"',
            f'data.mix_train_list="{mixed / "train.txt"}"', f'data.sparse_root="{sparse}"',
            f'data.sparse_train_list="{sparse / "all.txt"}"')


def test_training_data_lists_every_source_without_local_paths(tmp_path):
    pytest.importorskip("torch")
    from ronin_export.onnx_export import describe_training_data
    from ronin_training.config import load_config

    overrides = _lists(tmp_path)
    text = describe_training_data(load_config(None, overrides + ("optim.sparse_weight=1.0",), "resnet"))
    assert text == ("oxiod (train.txt, 2 sequences) + sim (train.txt, 1 sequence) mixed in"
                    " + ilc (all.txt, 3 sequences) at their waypoints")
    assert str(tmp_path) not in text
    dense_only = describe_training_data(load_config(None, overrides + ("optim.sparse_weight=0.0",), "resnet"))
    assert "ilc" not in dense_only and dense_only.startswith("oxiod (train.txt, 2 sequences)")
