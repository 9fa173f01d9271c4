"""EGAG, fusion parts, the dual-branch network and partial freezing."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from depth_toys import TINY

from transgrasp.core.config import load_yaml
from transgrasp.core.errors import InputError
from transgrasp.depth import (
    AdditiveFusion,
    DepthModelConfig,
    EdgeGatedFusion,
    build_depth_net,
    edge_to_scale,
    freeze_encoder_stages,
)
from transgrasp.training.depth import DepthRunConfig

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
def _feats(seed: int, c: int = 8, h: int = 6, w: int = 10) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return torch.randn(2, c, h, w, generator=g), torch.randn(2, c, h, w, generator=g)


def test_egag_shapes_and_alpha_range():
    f_rgb, f_depth = _feats(0)
    edge = torch.rand(2, 1, 6, 10)
    fusion = EdgeGatedFusion(8, gate_kernel=3).eval()
    with torch.no_grad():
        alpha = fusion.gate(f_rgb, f_depth, edge)
        out = fusion(f_rgb, f_depth, edge)
    assert out.shape == (2, 8, 6, 10)
    assert alpha.shape == (2, 8, 6, 10)
    assert float(alpha.min()) >= 0.0 and float(alpha.max()) <= 1.0
    assert 0.05 < float(alpha.mean()) < 0.95  # a fresh gate is neither shut nor wide open


def test_egag_closed_gate_suppresses_rgb_guidance():
    """With E_mask = 0 and W_g pushing alpha -> 0, the fused features do not depend on F_rgb."""
    fusion = EdgeGatedFusion(8).eval()
    f_rgb_a, f_depth = _feats(1)
    f_rgb_b, _ = _feats(2)
    edge0 = torch.zeros(2, 1, 6, 10)
    with torch.no_grad():
        open_a, open_b = fusion(f_rgb_a, f_depth, edge0), fusion(f_rgb_b, f_depth, edge0)
        assert float((open_a - open_b).abs().max()) > 1e-2  # a default gate lets RGB through
        fusion.w_g.weight.zero_()
        fusion.w_g.weight[:, -1] = 80.0  # the edge channel opens the gate...
        fusion.w_g.bias.fill_(-40.0)  # ...which is shut without an edge
        alpha = fusion.gate(f_rgb_a, f_depth, edge0)
        assert float(alpha.max()) < 1e-15
        out_a, out_b = fusion(f_rgb_a, f_depth, edge0), fusion(f_rgb_b, f_depth, edge0)
        torch.testing.assert_close(out_a, out_b, atol=1e-6, rtol=0)
        # and the same gate, opened by an edge everywhere, lets F_rgb change the output again
        edge1 = torch.ones(2, 1, 6, 10)
        assert float(fusion.gate(f_rgb_a, f_depth, edge1).min()) > 1 - 1e-15
        assert float((fusion(f_rgb_a, f_depth, edge1) - fusion(f_rgb_b, f_depth, edge1)).abs().max()) > 1e-2


def test_additive_fusion_is_tdcnet_sum():
    f_rgb, f_depth = _feats(3)
    out = AdditiveFusion(8)(f_rgb, f_depth, torch.ones(2, 1, 6, 10))
    torch.testing.assert_close(out, f_rgb + f_depth)


def test_edge_to_scale_keeps_thin_contours():
    edge = torch.zeros(1, 1, 48, 64)
    edge[0, 0, 20, :] = 1.0  # a one-pixel horizontal contour
    small = edge_to_scale(edge, (3, 4))  # stride 16
    assert small.shape == (1, 1, 3, 4)
    assert torch.equal(small[0, 0, 1], torch.ones(4))  # row 20 lies in cell row 1 (16..31)
    assert float(small[0, 0, 0].sum()) == 0.0 and float(small[0, 0, 2].sum()) == 0.0


@pytest.mark.parametrize("fusion", ["egag", "add"])
def test_network_forward_shapes_nonnegative_and_gates(fusion):
    cfg = DepthModelConfig(**{**TINY.__dict__, "fusion": fusion})
    net = build_depth_net(cfg).eval()
    rgb = torch.rand(2, 3, 48, 64)
    depth = torch.rand(2, 1, 48, 64) * 0.5 + 0.4
    depth[:, :, 10:20, 10:30] = 0.0
    with torch.no_grad():
        out = net(rgb, depth, torch.rand(2, 1, 48, 64))
        gates = net.gates(rgb, depth, None)
    assert out.shape == (2, 1, 48, 64)
    assert float(out.min()) >= 0.0
    assert torch.all(torch.isfinite(out))
    if fusion == "egag":
        assert [tuple(g.shape[-2:]) for g in gates] == [(24, 32), (12, 16), (6, 8), (3, 4)]
        assert all(float(g.min()) >= 0 and float(g.max()) <= 1 for g in gates)
    else:
        assert gates == []
        assert not net.uses_edges


def test_network_rejects_sizes_it_cannot_stride():
    net = build_depth_net(TINY).eval()
    with pytest.raises(InputError, match="multiple of 16"):
        net(torch.rand(1, 3, 50, 64), torch.rand(1, 1, 50, 64))
    with pytest.raises(InputError, match="differ"):
        net(torch.rand(1, 3, 48, 64), torch.rand(1, 1, 32, 64))


def test_freezing_leaves_frozen_parameters_and_norm_statistics_unchanged():
    net = build_depth_net(TINY)
    frozen = freeze_encoder_stages(net, 3)
    assert frozen and all(n.startswith(("depth_branch.", "rgb_branch.")) for n in frozen)
    assert any(n.startswith("depth_branch.stages.3") for n, p in net.named_parameters() if p.requires_grad)
    assert not any(".stages.3" in n for n in frozen)
    net.train()
    before = {k: v.clone() for k, v in net.state_dict().items()}
    opt = torch.optim.AdamW([p for p in net.parameters() if p.requires_grad], lr=1e-2)
    rgb, depth = torch.rand(2, 3, 48, 64), torch.rand(2, 1, 48, 64) + 0.3
    loss = (net(rgb, depth, torch.rand(2, 1, 48, 64)) - 0.5).abs().mean()
    loss.backward()
    opt.step()
    after = net.state_dict()
    for name in frozen:
        assert torch.equal(before[name], after[name]), name
    frozen_norms = ("depth_branch.stem.1", "depth_branch.stages.0.0.bn1", "depth_branch.stages.2.0.bn2")
    for key in before:
        if key.startswith(frozen_norms):
            assert torch.equal(before[key], after[key]), key  # BatchNorm running statistics stay fixed
    assert not torch.equal(before["decoder.0.0.weight"], after["decoder.0.0.weight"])
    assert not torch.equal(before["fusions.0.w_g.weight"], after["fusions.0.w_g.weight"])  # gates still train
    late = "depth_branch.stages.3.0.conv1.weight"
    assert not torch.equal(before[late], after[late])


def test_freeze_rejects_bad_stage_count():
    with pytest.raises(InputError, match=r"0\.\.4"):
        freeze_encoder_stages(build_depth_net(TINY), 5)


@pytest.mark.parametrize("name", ["depth_lite.yaml", "depth_baseline.yaml", "depth_full.yaml", "depth_finetune.yaml"])
def test_presets_load_and_differ_only_in_parts(name):
    cfg = load_yaml(DepthRunConfig, CONFIGS / name)
    assert (cfg.model.input_width, cfg.model.input_height) == (320, 240)
    assert cfg.model.channels == (24, 48, 96, 192)
    assert cfg.train.optim.name == "adamw" and cfg.train.batch_size == 8
    if name == "depth_baseline.yaml":
        lite = load_yaml(DepthRunConfig, CONFIGS / "depth_lite.yaml")
        assert cfg.model.fusion == "add" and lite.model.fusion == "egag"
        assert {k: v for k, v in cfg.model.__dict__.items() if k != "fusion"} == {
            k: v for k, v in lite.model.__dict__.items() if k != "fusion"
        }
    if name == "depth_finetune.yaml":
        assert cfg.freeze_stages == 3
