"""``ModelConfig.unet_dropout``: channel dropout in the U-Net and unit dropout in its heads while
training, nothing at inference, and a network without it unchanged (old checkpoints load)."""

from __future__ import annotations

import dataclasses

import pytest
import torch

pytest.importorskip("bimanual_policies")

from bimanual_policies.config import ModelConfig, get_config  # noqa: E402
from bimanual_policies.model import VoxelUNet, random_batch  # noqa: E402


def _args(cfg: ModelConfig):
    b = random_batch(cfg, 10, 16, batch=2, seed=3)
    return b["voxels"], b["low_dim"], b["lang"], b["lang_mask"], b["arm"]


def test_dropout_acts_in_training_only_and_inference_is_the_plain_network():
    base = get_config("cpu-small").model
    assert base.unet_dropout == 0.0
    cfg = dataclasses.replace(base, unet_dropout=0.3)
    torch.manual_seed(0)
    plain = VoxelUNet(base, 10, 16)
    torch.manual_seed(0)
    dropped = VoxelUNet(cfg, 10, 16)
    # The same parameters under the same names, so the plain network's weights load into it.
    ours = {k: v.shape for k, v in dropped.state_dict().items()}
    theirs = {k: v.shape for k, v in plain.state_dict().items()}
    assert len(ours) == len(theirs)
    heads = [k for k in theirs if k.startswith("heads.")]
    renamed = {k: k.replace("heads.2.", "heads.3.").replace("heads.4.", "heads.6.") for k in heads}
    state = {renamed.get(k, k): v for k, v in plain.state_dict().items()}
    dropped.load_state_dict(state)
    args = _args(base)
    with torch.no_grad():
        plain.eval(), dropped.eval()
        a, b = plain(*args), dropped(*args)
        assert torch.equal(a.translation, b.translation)
        assert torch.equal(a.rotation, b.rotation)
        dropped.train()
        torch.manual_seed(1)
        c = dropped(*args)
        torch.manual_seed(1)
        c_again = dropped(*args)
        torch.manual_seed(2)
        d = dropped(*args)
    assert torch.equal(c.translation, c_again.translation)  # the masks follow the seed
    assert not torch.allclose(c.translation, a.translation)
    assert not torch.allclose(c.translation, d.translation)
    with pytest.raises(ValueError, match="unet_dropout"):
        dataclasses.replace(base, unet_dropout=1.0)
