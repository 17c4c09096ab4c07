"""The animation: the observed frames, then the predicted ones, every panel in step."""
from __future__ import annotations

import pytest
from PIL import Image

from skelrepro.eval.evaluation import evaluate
from skelrepro.experiments.evaldata import eval_data
from skelrepro.models.zero_velocity import zero_velocity
from skelrepro.reporting.animation import animate_window, save_gif, window_of


@pytest.fixture
def scored(synthetic_root):
    data = eval_data("h36m", synthetic_root, "walking")
    return evaluate(data, "walking", "srnn8", 10, zero_velocity)


def test_a_window_plays_its_context_then_its_future_as_a_gif(scored, tmp_path):
    anim = animate_window(scored.observed[0], scored.target[0], {"zero-velocity": scored.pred[0]}, "h36m",
                          context=6, title="walking")
    html = anim.to_jshtml()
    assert "<script" in html and len(html) < 1_000_000
    path = save_gif(anim, tmp_path, "walking")
    gif = Image.open(tmp_path / "figures" / "walking.gif")
    assert gif.n_frames == 6 + 10 and path.name == "walking.gif"
    assert gif.size[0] >= 640  # read on a projector


def test_a_prediction_of_another_length_is_refused(scored):
    with pytest.raises(ValueError, match="ground truth's 10 frames"):
        animate_window(scored.observed[0], scored.target[0], {"short": scored.pred[0][:5]}, "h36m")


def test_the_window_is_one_every_method_was_scored_on(scored):
    evals = {("a", "h36m", "walking", 10): scored, ("b", "h36m", "walking", 10): scored,
             ("a", "h36m", "eating", 10): scored}
    args = window_of(evals, ("a", "b"), {"a": "A (ours)"}, t_out=10)
    assert set(args["predictions"]) == {"A (ours)", "b"} and "walking" in args["title"]
    with pytest.raises(ValueError, match="no window was scored"):
        window_of(evals, ("a", "c"), {}, t_out=10)
