"""CSS (Li et al. 2018): sizes and shapes of the official graph, the rollout's windows and
scheduled sampling, the discriminator's fake sequence, the two updates of a GAN iteration,
and a run through the engine (resumed bit-exactly, scored through the predictor seam)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest
import torch

from skelrepro.data.manifest import data_id
from skelrepro.data.specs import get_spec
from skelrepro.experiments import evaldata as ex
from skelrepro.models.css import CSS, PADDING, VARIANTS, part_counts
from skelrepro.training.loop import TrainRequest, train
from skelrepro.training.runs import POOLED, RunConfig, snapshot_path

# Fewer filters and a smaller code: the same graph and updates at a fraction of the cost
NARROW = dict(filters=2, d_filters=2, code=16)


def _model(variant="css", dataset="h36m", seed=0, **changes) -> CSS:
    config = dataclasses.replace(VARIANTS[variant], **changes)
    dim = len(get_spec(dataset).used_dims)
    return CSS(config, dim, get_spec(dataset).actions, PADDING[dataset], torch.Generator().manual_seed(seed))


@pytest.mark.parametrize("dataset, expected", [
    # counted on the official TF graph: generator (LTE, STE, decoder), discriminator, and the
    # LTE's never-trained class logits (15 or 8 columns of its last layer)
    ("h36m", dict(generator=5_925_061, discriminator=10_689_025, lte=3_650_831, ste=1_721_728,
                  decoder=552_502, dead_logits=94_095)),
    ("cmu", dict(generator=3_373_390, discriminator=6_230_785, lte=1_942_920, ste=869_760,
                 decoder=560_710, dead_logits=24_584)),
])
def test_sizes_match_the_official_graph(dataset, expected):
    assert part_counts(_model(dataset=dataset)) == expected


def test_tf_same_padding_on_h36m_and_valid_on_cmu():
    h36m, cmu = _model(), _model(dataset="cmu")
    # F.pad tuples (dim left, dim right, time top, time bottom): TF puts the odd pixel last
    assert h36m.lte.pads == [(2, 3, 0, 1), (3, 3, 0, 1), (2, 3, 0, 1)]
    assert h36m.ste.pads == [(2, 3, 0, 0), (3, 3, 0, 0), (2, 3, 0, 1)]
    assert h36m.disc.pads == [(2, 3, 0, 1), (3, 3, 0, 0), (2, 3, 0, 1)]
    assert (h36m.lte.out_shape, h36m.ste.out_shape, h36m.disc.out_shape) == ((7, 7, 128), (3, 7, 128), (10, 7, 256))
    assert all(p == (0, 0, 0, 0) for e in (cmu.lte, cmu.ste, cmu.disc) for p in e.pads)
    assert (cmu.lte.out_shape, cmu.ste.out_shape, cmu.disc.out_shape) == ((6, 4, 128), (2, 4, 128), (9, 4, 256))


@torch.no_grad()
def test_the_test_rollout_is_autoregressive_and_reads_both_encoders():
    model = _model().eval()
    obs = torch.randn(2, 50, 54)
    long = model.predict(obs, 25)
    torch.testing.assert_close(model.predict(obs, 10), long[:, :10])  # short-term: its first frames
    early = obs.clone()
    early[:, :30] += 1.0  # only the long-term encoder sees frames 0..29
    assert not torch.allclose(model.predict(early, 25), long)
    last = obs.clone()
    last[:, 49] += 1.0  # the long-term encoder never sees frame 49; the window ends on it
    assert not torch.allclose(model.predict(last, 1), long[:, :1])


def _teacher_forced(model: CSS, x: torch.Tensor, windows: list[torch.Tensor]) -> torch.Tensor:
    h_long = model.lte(x[:, :49], None)[:, :512]
    outs = []
    for win in windows:
        h = torch.nn.functional.leaky_relu(model.dec_1(torch.cat([h_long, model.ste(win, None)], 1)), 0.2)
        outs.append(model.dec_2(h) + win[:, -1])
    return torch.stack(outs, 1)


@torch.no_grad()
@pytest.mark.parametrize("variant", ["css", "css_fixed"])
def test_scheduled_sampling_mixes_the_official_frame(variant):
    """With the prediction's weight at 0 the windows are the true frames: 50+t after step t
    when fixed, 51+t as the official code slices (its last frame skips one)."""
    model = _model(variant, sampling=0.0).eval()
    x = torch.randn(2, 75, 54)
    shift = 1 if variant == "css" else 0
    windows = [x[:, 30:50]]
    for t in range(3):
        windows.append(torch.cat([windows[-1][:, 1:], x[:, 50 + t + shift][:, None]], 1))
    torch.testing.assert_close(model.rollout(x[:, :50], 4, x[:, 50:]), _teacher_forced(model, x, windows))


def test_the_fake_sequence_as_the_official_code_builds_it():
    x, pred = torch.arange(75.0)[None, :, None], -torch.arange(1.0, 26.0)[None, :, None]
    faithful, fixed = _model().fake(x, pred), _model("css_fixed").fake(x, pred)
    assert faithful.shape == fixed.shape == (1, 75, 1)
    assert faithful[0, :, 0].tolist() == [*range(49), 50, *pred[0, :, 0].tolist()]  # 49 skipped, 50 repeated
    assert fixed[0, :, 0].tolist() == [*range(50), *pred[0, :, 0].tolist()]


def _params(ps):
    return [p.detach().clone() for p in ps]


def _changed(before, ps):
    return [not torch.equal(a, p) for a, p in zip(before, ps)]


def test_each_update_steps_only_its_network():
    model = _model(**NARROW)
    opt, _ = model.configure_optimizer()
    gen, disc = model.generator_parameters(), model.discriminator_parameters()
    x, labels = torch.randn(4, 75, 54), model.labels(["walking", "eating", "walking", "sitting"])
    g0, d0 = _params(gen), _params(disc)
    model.d_step(x, labels, opt, torch.Generator().manual_seed(1))
    assert not any(_changed(g0, gen)) and all(_changed(d0, disc))
    d1 = _params(disc)
    model.g_step(x, labels, opt, torch.Generator().manual_seed(2))
    assert not any(_changed(d1, disc))
    assert all(_changed(g0, gen))
    assert all(s["step"] == 1 for s in opt.state.values())  # one Adam step each, as two Adams count


class _Recorder:
    """An optimizer that keeps the gradients it is asked to step with."""

    def __init__(self, model):
        self.params, self.grads = list(model.parameters()), None

    def zero_grad(self, set_to_none=True):
        for p in self.params:
            p.grad = None

    def step(self):
        self.grads = [None if p.grad is None else p.grad.clone() for p in self.params]


def test_the_generator_update_gives_autograds_gradients_and_none_to_the_discriminator():
    """g_step asks no gradient of the discriminator's weights; the generator's gradients are
    bit for bit those of plain autograd through both networks."""
    x, actions = torch.randn(4, 75, 54), ["walking", "eating", "walking", "sitting"]
    reference = _model(**NARROW).train()
    labels = reference.labels(actions)
    g = torch.Generator().manual_seed(3)
    s = reference.config.observed
    predicted = reference.rollout(x[:, :s], 25, x[:, s:], g)
    score = reference.discriminate(reference.fake(x, predicted), labels, g)
    loss = (torch.nn.functional.mse_loss(predicted, x[:, s:]) + reference.config.gan
            * torch.nn.functional.binary_cross_entropy_with_logits(score, torch.ones_like(score)))
    loss.backward()
    model = _model(**NARROW).train()
    recorder = _Recorder(model)
    model.g_step(x, labels, recorder, torch.Generator().manual_seed(3))
    own = {id(p) for p in model.generator_parameters()}
    for (name, ref), p, got in zip(reference.named_parameters(), recorder.params, recorder.grads):
        if id(p) in own:
            assert got is not None and torch.equal(got, ref.grad), name
        else:
            assert got is None and ref.grad is not None, name
    assert all(p.requires_grad for p in model.parameters())


def test_the_discriminator_update_in_one_batch_equals_two_passes():
    """d_step sends the real and the fake windows through the discriminator as one batch,
    with the masks two passes would draw: loss and gradients as two passes, to float32
    tolerance (other masks would move them far more)."""
    x, actions = torch.randn(4, 75, 54), ["walking", "eating", "walking", "sitting"]
    reference = _model(**NARROW).train()
    labels = reference.labels(actions)
    g = torch.Generator().manual_seed(4)
    s = reference.config.observed
    with torch.no_grad():
        predicted = reference.rollout(x[:, :s], 25, x[:, s:], g)
    real = reference.discriminate(x, labels, g)
    fake = reference.discriminate(reference.fake(x, predicted), labels, g)
    bce = torch.nn.functional.binary_cross_entropy_with_logits
    loss = bce(real, torch.ones_like(real)) + bce(fake, torch.zeros_like(fake))
    loss.backward()
    model = _model(**NARROW).train()
    recorder = _Recorder(model)
    got = model.d_step(x, labels, recorder, torch.Generator().manual_seed(4))
    torch.testing.assert_close(got, loss.detach())
    own = {id(p) for p in model.discriminator_parameters()}
    for (name, ref), p, grad in zip(reference.named_parameters(), recorder.params, recorder.grads):
        if id(p) in own:
            torch.testing.assert_close(grad, ref.grad, msg=name)
        else:
            assert grad is None, name


def test_the_fused_adam_steps_as_the_reference_adam():
    """The model's fused Adam moves every parameter as torch's reference (for-each) Adam with
    the same groups, to float32 tolerance, over a GAN iteration."""
    models = [_model(**NARROW).train() for _ in range(2)]
    fused, _ = models[0].configure_optimizer()
    index = {id(p): i for i, p in enumerate(models[0].parameters())}
    twin = list(models[1].parameters())
    c = models[1].config
    reference = torch.optim.Adam([{"params": [twin[index[id(p)]] for p in group["params"]],
                                   "weight_decay": group["weight_decay"]} for group in fused.param_groups],
                                 lr=c.lr, betas=(0.9, 0.999), eps=1e-8, foreach=True, fused=False)
    assert all(g["fused"] for g in fused.param_groups) and not any(g["fused"] for g in reference.param_groups)
    for model, opt in zip(models, (fused, reference)):
        draws = torch.Generator().manual_seed(5)
        draw = lambda: (torch.randn(4, 75, 54, generator=draws), ["walking", "eating"] * 2)  # noqa: E731
        for _ in range(2):
            model.train_step(draw, 25, opt, torch.Generator().manual_seed(6))
    for (name, a), b in zip(models[0].named_parameters(), models[1].parameters()):
        torch.testing.assert_close(a, b, msg=name)
    assert any(not torch.equal(a, b) for a, b in zip(models[0].parameters(), _model(**NARROW).parameters()))


def test_without_the_gan_term_the_discriminator_never_moves():
    model = _model("css_no_gan")
    opt, _ = model.configure_optimizer()
    d0 = _params(model.discriminator_parameters())
    draw = lambda: (torch.randn(2, 75, 54), ["walking", "eating"])  # noqa: E731
    model.train_step(draw, 25, opt, torch.Generator().manual_seed(0))
    assert not any(_changed(d0, model.discriminator_parameters()))
    assert set(model.terms) == {"mse", "adversarial"}


def test_a_css_run_resumes_bit_exactly_and_predicts_through_the_seam(synthetic_root, tmp_path, monkeypatch):
    # the official graph, narrowed: the full one costs seconds per CPU iteration (2 minutes of CI)
    monkeypatch.setitem(VARIANTS, "css_narrow", dataclasses.replace(VARIANTS["css"], **NARROW))
    run = RunConfig("h36m", POOLED, 25, family="css", variant="css_narrow")
    did = data_id(synthetic_root)
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    train([run], TrainRequest(synthetic_root, did, 2, cache=whole, checkpoint_every=1, progress=False))
    train([run], TrainRequest(synthetic_root, did, 2, cache=killed, checkpoint_every=1, stop_after=1, progress=False))
    train([run], TrainRequest(synthetic_root, did, 2, cache=killed, checkpoint_every=1, progress=False))
    a, b = (torch.load(snapshot_path(run, did, 2, c))["state"] for c in (whole, killed))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    log = pd.read_csv(whole / "runs" / run.key(did) / "log.csv")
    assert {"mse", "adversarial", "discriminator"} <= set(log.columns)
    monkeypatch.setenv("SKELREPRO_CACHE", str(whole))
    obs = np.random.default_rng(0).normal(size=(3, 50, 54))
    pred = ex.run_predictor(run, did, 2)(obs, 10)
    assert pred.shape == (3, 10, 54) and np.isfinite(pred).all()
