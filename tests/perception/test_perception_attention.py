"""E-CBAM: shapes, attention ranges, the equation itself, and the per-level wrapper."""

from __future__ import annotations

import torch
from det_toys import tiny_config

from transgrasp.perception.attention import ECBAM, AttentiveFPN, attention_blocks
from transgrasp.perception.config import AttentionConfig
from transgrasp.perception.model import FPN_LEVELS, build_backbone, build_detector


def test_ecbam_keeps_shape_and_maps_lie_in_unit_interval():
    block = ECBAM(32, reduction=4, kernel_size=7)
    x = torch.randn(2, 32, 9, 13) * 5
    with torch.no_grad():
        y, m_c, m_s = block.forward_with_maps(x)
    assert y.shape == x.shape
    assert m_c.shape == (2, 32, 1, 1) and m_s.shape == (2, 1, 9, 13)
    for m in (m_c, m_s):
        assert float(m.min()) >= 0.0 and float(m.max()) <= 1.0
    torch.testing.assert_close(block(x), y)


def test_ecbam_is_channel_then_spatial_attention():
    """F' = M_s(M_c(F) ⊗ F) ⊗ (M_c(F) ⊗ F), recomputed by hand from the block's weights."""
    torch.manual_seed(1)
    block = ECBAM(8, reduction=2, kernel_size=3)
    x = torch.randn(1, 8, 5, 6)
    w1 = block.channel.mlp[0].weight[:, :, 0, 0]
    w2 = block.channel.mlp[2].weight[:, :, 0, 0]

    def mlp(v):
        return w2 @ torch.relu(w1 @ v)

    avg = x.mean(dim=(2, 3))[0]
    mx = x.amax(dim=(2, 3))[0]
    m_c = torch.sigmoid(mlp(avg) + mlp(mx))
    g = x * m_c[None, :, None, None]
    desc = torch.stack([g.mean(1)[0], g.amax(1)[0]])
    m_s = torch.sigmoid(torch.nn.functional.conv2d(desc[None], block.spatial.conv.weight, padding=1))
    torch.testing.assert_close(block(x), m_s * g)


def test_baseline_levels_are_identity_and_full_levels_attend():
    off = attention_blocks(FPN_LEVELS, 16, AttentionConfig(enabled=False))
    on = attention_blocks(FPN_LEVELS, 16, AttentionConfig(enabled=True, reduction=4))
    assert all(isinstance(off[k], torch.nn.Identity) for k in FPN_LEVELS)
    assert all(isinstance(on[k], ECBAM) for k in FPN_LEVELS)
    cfg = tiny_config()
    fpn = build_backbone(cfg.backbone)
    wrapped = AttentiveFPN(fpn, attention_blocks(FPN_LEVELS, 32, cfg.attention))
    x = torch.rand(1, 3, 64, 64)
    with torch.no_grad():
        feats = wrapped(x)
        maps = wrapped.attention_maps(x)
    assert list(feats) == list(FPN_LEVELS)
    assert [tuple(f.shape[-2:]) for f in feats.values()] == [(16, 16), (8, 8), (4, 4), (2, 2), (1, 1)]
    assert set(maps) == set(FPN_LEVELS)
    assert all(float(ms.min()) >= 0 and float(ms.max()) <= 1 for _, ms in maps.values())
    # identity wrapper gives exactly the FPN output
    plain = AttentiveFPN(fpn, attention_blocks(FPN_LEVELS, 32, AttentionConfig(enabled=False)))
    for a, b in zip(plain(x).values(), fpn(x).values()):
        torch.testing.assert_close(a, b)


def test_detector_state_dict_has_attention_only_when_enabled():
    with_att = build_detector(tiny_config(variant_attention=True)).state_dict()
    without = build_detector(tiny_config(variant_attention=False)).state_dict()
    assert any(k.startswith("backbone.attention.pool.") for k in with_att)
    assert not any(k.startswith("backbone.attention.") for k in without)
