"""The baselines' evaluation: a 25-frame model's short-term rows are its first frames."""
import numpy as np

from skelrepro.experiments.records import first_frames


def test_shorter_horizons_are_read_from_one_rollout():
    calls = []

    def predict(observed, t_out):  # an autoregressive stand-in: frame k depends on frames < k
        calls.append(t_out)
        return np.cumsum(np.repeat(observed[:, -1:], t_out, axis=1), axis=1)

    f = first_frames(predict, 25)
    obs = np.random.default_rng(0).normal(size=(3, 50, 4))
    short, long = f(obs, 10), f(obs, 25)
    assert calls == [25]  # one rollout for both horizons of the same windows
    np.testing.assert_array_equal(short, predict(obs, 10))
    np.testing.assert_array_equal(long, predict(obs, 25))
    f(obs + 1.0, 10)  # other windows: a rollout of their own
    assert calls == [25, 10, 25, 25]
