"""The Merging network: size, initialisation, residual merge, and the two flattenings."""
from __future__ import annotations

import dataclasses

import torch

from skelrepro.models.merging import VARIANTS, Merging, MergingConfig, parameter_count


def test_official_size_and_initialisation():
    model = Merging(MergingConfig(), 10, 54, torch.Generator().manual_seed(0))
    assert parameter_count(MergingConfig(), 10, 54) == 359_774  # docs/protocol.md#the-merging-network
    assert sum(p.numel() for p in model.parameters()) == 359_774
    assert model.weights.tolist() == [0.5, 0.5]  # w_s, w_t
    weights = torch.cat([p.flatten() for p in model.layers.parameters()])
    assert weights.abs().max() <= 0.01 and weights.abs().max() > 0.009
    # long-term and CMU sizes follow from T * D
    assert sum(p.numel() for p in Merging(MergingConfig(), 25, 70).parameters()) == parameter_count(
        MergingConfig(), 25, 70)


@torch.no_grad()
def test_output_is_the_weighted_merge_plus_the_mlp():
    torch.manual_seed(0)
    model = Merging(MergingConfig(), 3, 4, torch.Generator().manual_seed(1)).double()
    p_s, p_t = torch.randn(5, 3, 4, dtype=torch.float64), torch.randn(5, 3, 4, dtype=torch.float64)
    m = 0.5 * p_s + 0.5 * p_t
    y = m.reshape(5, 12)
    for layer in model.layers:  # LeakyReLU after every layer, the last one too
        y = torch.where(layer(y) > 0, layer(y), 0.2 * layer(y))
    torch.testing.assert_close(model(p_s, p_t), m + y.reshape(5, 3, 4))
    for layer in model.layers:  # with the MLP silenced, the merge is all that is left
        layer.weight.zero_()
        layer.bias.zero_()
    torch.testing.assert_close(model(p_s, p_t), m)


@torch.no_grad()
def test_per_sample_flattening_keeps_samples_apart_and_the_official_one_mixes_them():
    g = torch.Generator().manual_seed(3)
    p_s, p_t = (torch.randn(4, 3, 2, generator=g, dtype=torch.float64) for _ in range(2))
    changed = p_s.clone()
    changed[0] += 1.0
    for name, mixes in (("merging", False), ("merging_official_flatten", True)):
        # large weights, in float64: the official U(-0.01, 0.01) MLP's response to one
        # sample would round away against the merge it is added to
        config = dataclasses.replace(VARIANTS[name], init=0.5)
        model = Merging(config, 3, 2, torch.Generator().manual_seed(2)).double()
        a, b = model(p_s, p_t), model(changed, p_t)
        assert not torch.equal(a[0], b[0])
        assert (not torch.equal(a[1:], b[1:])) == mixes, name
