"""Says whether an exercise's answer is right, and gives a hint when it is not.

Each check recomputes what the exercise asks for with its solution (``solutions/``, which
``tests/test_solutions.py`` holds against values found another way), compares it with the
student's ``answer`` and says right or wrong. A hint names what to look at, never the
expected number. ``answer = None`` (the cell as handed out) costs nothing: the check only
says that it waits for an answer.
"""
from __future__ import annotations

import importlib.util
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

SOLUTIONS = Path(__file__).resolve().parent / "solutions"


def _solutions(name: str):
    spec = importlib.util.spec_from_file_location(f"solutions_{name}", SOLUTIONS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@dataclass(frozen=True)
class Verdict:
    """What a check says: ``right`` is True, False, or None while no answer is given."""
    exercise: str
    right: bool | None
    says: str

    def __str__(self) -> str:
        mark = {True: "Right", False: "Not yet", None: "Waiting for an answer"}[self.right]
        return f"Exercise {self.exercise}: {mark}. {self.says}"

    __repr__ = __str__

    def _repr_markdown_(self) -> str:
        mark = {True: "✅ **Right.**", False: "❌ **Not yet.**", None: "✏️ **Waiting for an answer.**"}[self.right]
        return f"Exercise {self.exercise}: {mark} {self.says}"


@dataclass(frozen=True)
class Exercise:
    """One exercise's check. ``expected`` computes the right answer from the notebook's
    arguments; ``judge(answer, expected)`` returns None when the answer is right, else a
    hint; ``form`` says what ``answer`` should be; ``then`` is the question a right answer
    leads on to (the exercise's "explain")."""
    name: str
    form: str
    expected: Callable
    judge: Callable[[object, object], str | None]
    then: str

    def __call__(self, answer, *args, **kwargs) -> Verdict:
        if answer is None:
            return Verdict(self.name, None, f"Set `answer` to {self.form}, then run this cell again.")
        want = self.expected(*args, **kwargs)
        try:
            hint = self.judge(answer, want)
        except (KeyError, IndexError, TypeError, ValueError, AttributeError) as e:
            hint = f"`answer` should be {self.form} ({type(e).__name__}: {e})."
        return Verdict(self.name, hint is None, self.then if hint is None else hint)


# ---------------------------------------------------------------- comparing numbers and tables
def close(a, b, rel: float = 1e-6, abs_: float = 1e-9) -> bool:
    a, b = float(a), float(b)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return math.isclose(a, b, rel_tol=rel, abs_tol=abs_)


def _series(answer, keys: list[str], value: str) -> pd.Series:
    """A table answer as one Series indexed by ``keys``: a DataFrame with those columns
    (or that index) and ``value``, or already such a Series."""
    if isinstance(answer, pd.Series):
        return answer
    frame = pd.DataFrame(answer)
    if not set(keys) <= set(frame.columns):
        frame = frame.reset_index()
    missing = [c for c in [*keys, value] if c not in frame.columns]
    if missing:
        raise KeyError(f"no column {', '.join(map(repr, missing))}")
    return frame.set_index(keys)[value]


def _table_hint(got: pd.Series, want: pd.Series, what: str, rel: float = 1e-6) -> str | None:
    """None when every row of ``want`` is in ``got`` with the same value; else what is off,
    by row name, not by value."""
    missing = [k for k in want.index if k not in got.index]
    if missing:
        return f"rows are missing, e.g. {missing[0]!r}: {what}"
    off = [k for k in want.index if not close(got.loc[k], want.loc[k], rel)]
    if off:
        return f"{len(off)} of {len(want)} rows differ, e.g. {off[0]!r}: {what}"
    return None


# ---------------------------------------------------------------- 01: the data and the metric
def _expected_1_1(ctx, dataset="h36m", action="walking"):
    sets = _solutions("ex01_data").eight_window_spread(ctx, dataset, action)
    return {"rank": int(sets["rank"].iloc[0]), "range": float(sets["MoF25"].max() - sets["MoF25"].min())}


def _judge_1_1(answer, want):
    if int(answer["rank"]) != want["rank"]:
        return ("the rank is off. Rank 1 is the set with the lowest MoF: count the sets whose MoF is "
                "below set 0's and add one. Set 0 is windows 0-7 of `win256`, the paper's `srnn8`.")
    if not close(answer["range"], want["range"]):
        return ("the rank is right, the range is not. A set's MoF is the mean over its 8 windows of each "
                "window's mean error over the 25 frames (`evaluate(...).errors` is windows x frames); "
                "the range is the largest set's MoF minus the smallest's.")
    return None


ex_1_1 = Exercise("1.1", '`{"rank": ..., "range": ...}` (set 0\'s rank among the sets, 1 = lowest '
                  'error; the largest minus the smallest set MoF)', _expected_1_1, _judge_1_1,
                  "Now explain: is the paper's set typical, and could the windows alone move a "
                  "number by as much as the gaps between the paper's rows?")


def _expected_1_2(ctx, dataset="h36m", action="walking", frame=9):
    moved = _solutions("ex01_data").kept_dims_matter(ctx, dataset, action, frame)
    return {"error": moved["error"], "scored": moved["scored joint turned"],
            "unscored": moved["unscored joint turned"]}


def _judge_1_2(answer, want):
    if not close(answer["error"], want["error"]):
        return ("the untouched error is off: score frame index 9 (the 10th) of window 0 of "
                "zero-velocity's `srnn8` prediction, before you turn anything.")
    if not float(answer["scored"]) > float(answer["error"]) + 1e-9:
        return ("turning your 'scored' joint did not change the error, so the metric does not score "
                "it: pick a joint whose Euler angles move in the ground truth window.")
    unscored = float(answer["unscored"])
    if math.isnan(want["unscored"]):
        return None if math.isnan(unscored) or close(unscored, answer["error"]) else (
            "this dataset scores every joint the ground truth moves; a joint that does not move "
            "changes nothing.")
    if not close(unscored, answer["error"]):
        return ("turning your 'unscored' joint changed the error, so it is scored: pick one whose "
                "Euler angles stay constant over the window (the metric drops those dims).")
    return None


ex_1_2 = Exercise("1.2", '`{"error": ..., "scored": ..., "unscored": ...}` (the frame\'s error, then '
                  'with a scored joint turned, then with an unscored one turned)',
                  _expected_1_2, _judge_1_2,
                  "Now explain: what can a model gain, or lose, on a dim that never moves?")


# ---------------------------------------------------------------- 02: SkelNet
def _judge_2_1(answer, want):
    skelnet, plain = float(answer["skelnet"]), float(answer["no_residual"])
    if not (skelnet > 0 and plain > 0):
        return "both distances are norms of a difference of frames: positive numbers."
    if not skelnet < 0.5 * plain:
        return ("with the residual connection the net adds a small change to the last observed pose; "
                "without it, it outputs a pose from scratch. Measure each first predicted frame against "
                "the last observed frame, with the same seed and window for both.")
    return None


ex_2_1 = Exercise("2.1", '`{"skelnet": ..., "no_residual": ...}` (each first predicted frame\'s '
                  'distance from the last observed one)',
                  lambda dataset="h36m": _solutions("ex02_skelnet").residual_at_init(dataset), _judge_2_1,
                  "Now explain: which of the two starts training as zero-velocity, and what must "
                  "the other learn first?")


def _judge_2_2(answer, want):
    got = int(answer)
    if got == want:
        return None
    if got < want:
        return ("too few: count every layer's biases (one per output unit) and the shared layer, which "
                "reads all G branches' last layers at once.")
    return ("too many: the branches are 64-128-64, each reads only its own part's dims (the `five` "
            "partition), and the shared layer outputs the D dims of a pose once.")


ex_2_2 = Exercise("2.2", "an int (the parameters of the paper's widths, by the formulas)",
                  lambda dataset="h36m": _solutions("ex02_skelnet").paper_width_parameters(dataset)[1],
                  _judge_2_2, "Now explain: how does this compare with the official widths' count, "
                  "and with the C-RNN's?")


# ---------------------------------------------------------------- 03: robustness
def _expected_3_1(ctx, dataset="h36m", action="walking"):
    return _solutions("ex03_robustness").two_readings(ctx, dataset, action)


def _judge_3_1(answer, want):
    keys = ["level", "reading"]
    hint = _table_hint(_series(answer, keys, "std"), want.set_index(keys)["std"],
                       "a level read as a std is the std itself; read as a variance v, the std is sqrt(v).")
    return hint or _table_hint(_series(answer, keys, "MoF25"), want.set_index(keys)["MoF25"],
                               "score zero-velocity with `evaluate(data, action, \"srnn8\", 25, "
                               "zero_velocity, std)`: the std of each reading, not the level.")


ex_3_1 = Exercise("3.1", "a DataFrame with columns `level`, `reading` (\"std\" or \"variance\"), `std` "
                  "and `MoF25`", _expected_3_1, _judge_3_1,
                  "Now explain: at which level do the two readings differ most, and why must a "
                  "reproduction say which one it ran?")


def _expected_3_2(ctx, dataset="h36m", action="walking", std=0.3):
    return _solutions("ex03_robustness").noise_draws(ctx, dataset, action, std)


def _judge_3_2(answer, want):
    if answer["identical"] is not True and answer["identical"] is not np.True_:
        return ("draw `test_noise(windows, t_out, dim, std)` twice with the same arguments and compare "
                "the arrays element by element (`np.array_equal`).")
    if not close(answer["official"], want["official"]):
        return ("the MoF under the official noise is off: it is `evaluate(..., noise_std=std)` on "
                "`srnn8`, which adds `test_noise` itself.")
    fresh = np.asarray(answer["fresh"], dtype=float)
    if len(fresh) < 3 or not np.isfinite(fresh).all():
        return "give at least three MoF values, each under its own fresh draw."
    if np.allclose(fresh, want["official"]) or np.ptp(fresh) == 0:
        return ("your fresh draws give the official number: draw new noise for each, with its own "
                "random generator, and add it to the observed frames inside the predictor.")
    if not (np.abs(fresh / want["official"] - 1) < 0.5).all():
        return ("a fresh draw should move the MoF a little, not by half: add noise of the same std "
                "to the normalized observed frames only (the predictor's input).")
    return None


ex_3_2 = Exercise("3.2", '`{"identical": ..., "official": ..., "fresh": [...]}` (whether two official '
                  'draws are equal; zero-velocity\'s MoF25 under the official noise; under each fresh '
                  'draw)', _expected_3_2, _judge_3_2,
                  "Now explain: hold the spread of your fresh draws against the gaps between Table 4's "
                  "rows. Which of them could a new noise draw reverse?")


# ---------------------------------------------------------------- 04: Skel-TNet
def _expected_4_1(batch=16):
    m = _solutions("ex04_skeltnet")
    return {h: m.frame_products(h, batch) for h in (1024, 512)}


def _judge_4_1(answer, want):
    for h in (1024, 512):
        got = answer[h]
        macs, share = int(got["multiply-adds"]), float(got["GRU share"])
        if macs != want[h]["multiply-adds"]:
            ratio = macs / want[h]["multiply-adds"]
            if math.isclose(ratio, 1 / 16, rel_tol=1e-9):
                return f"H = {h}: that is one window; the batch holds 16."
            return (f"H = {h}: the multiply-adds are off. Each traced product costs input rows x its "
                    "in x its out; add every product of one frame.")
        if not close(share, want[h]["GRU share"]):
            return (f"H = {h}: the total is right, the GRU's share is not: the GRU is its gates and "
                    "its candidate, the products on [x; h].")
    return None


ex_4_1 = Exercise("4.1", '`{1024: {"multiply-adds": ..., "GRU share": ...}, 512: {...}}` (one '
                  'frame, batch 16)', _expected_4_1, _judge_4_1,
                  "Now explain from your formula: which terms grow as H squared, which as H, and "
                  "so why the GRU's share falls when H halves.")


def _judge_4_2(answer, want):
    gap = float(answer)
    if not gap < 1e-6:
        return ("the merge is not yet the plain average: set both learned weights to 0.5 and zero the "
                "last layer's weight and its bias, so the residual MLP adds nothing.")
    return None


ex_4_2 = Exercise("4.2", "a float (the largest |merged - (P_S + P_T) / 2| over the predicted frames)",
                  lambda: _solutions("ex04_skeltnet").merge_by_averaging(), _judge_4_2,
                  "Now explain: what would training have to find to beat this setting?")


# ---------------------------------------------------------------- 05: the ablations
def _expected_5_1(ctx, dataset="h36m"):
    return _solutions("ex05_ablations").interval_width(ctx, dataset).set_index("protocol")["width"].to_dict()


def _judge_5_1(answer, want):
    for protocol in ("srnn8", "win256"):
        if not close(answer[protocol], want[protocol]):
            return (f"the {protocol} width is off: it is `ci_high - ci_low` of `compare.gap(side(zv), "
                    "side(cv))`, with zv and cv dicts {(dataset, action): Evaluation} over every action.")
    return None


ex_5_1 = Exercise("5.1", '`{"srnn8": ..., "win256": ...}` (each 95% interval\'s width)',
                  _expected_5_1, _judge_5_1,
                  "Now explain: which of Table 3's gaps between the paper's rows could 8 windows "
                  "resolve, at the width you found?")


def _expected_5_2(table3, protocol="srnn8"):
    return _solutions("ex05_ablations").rows_ahead_of_zero_velocity(table3, protocol).set_index(
        ["dataset", "method"])["ahead"]


def _judge_5_2(answer, want):
    got = _series(answer, ["dataset", "method"], "ahead")
    flipped = not want.empty and all(close(-got.get(k, np.nan), v) for k, v in want.items())
    if flipped:
        return "the sign is reversed: ahead is zero-velocity's error minus the row's (> 0: the row is better)."
    return _table_hint(got, want, "use each dataset's `average` row on `srnn8`, and subtract the row's "
                       "value from zero-velocity's in the same dataset.")


ex_5_2 = Exercise("5.2", "a DataFrame with columns `dataset`, `method` and `ahead` (zero-velocity's "
                  "average minus the row's)", _expected_5_2, _judge_5_2,
                  "Now explain: for which datasets can these ablations say anything about the "
                  "architecture, and how did your prediction fare?")


# ---------------------------------------------------------------- 06: the summary
def _judge_6_1(answer, want):
    return _table_hint(_series(answer, ["table", "dataset"], "mean_abs_delta"), want.dropna(), "average |delta| over the cells of each (table, dataset); "
                       "take the absolute value before the mean.")


ex_6_1 = Exercise("6.1", "a Series of mean |ours - paper| indexed by (table, dataset), or a "
                  "DataFrame with columns `table`, `dataset`, `mean_abs_delta`",
                  lambda cells: _solutions("ex06_summary").mean_abs_delta(cells), _judge_6_1,
                  "Now explain: which table is furthest from the paper, and is it the one with "
                  "the smallest budget against the paper's?")


def _expected_6_2(cells):
    m = _solutions("ex06_summary")
    far = m.furthest_cell(cells)
    return {"table": far["table"], "dataset": far["dataset"], "method": far["method"],
            "action": far["action"], "delta": float(far["delta"]), "share above": m.share_above(cells)}


def _judge_6_2(answer, want):
    if not close(abs(float(answer["delta"])), abs(want["delta"])):
        return "that is not the furthest cell: sort by |delta|, not by delta."
    if not close(answer["delta"], want["delta"]):
        return "the right cell, the wrong side: delta is ours minus the paper's."
    if any(answer[k] != want[k] for k in ("table", "dataset", "method", "action")):
        return "the distance is right but the cell is named wrong: read its table, dataset, method and action."
    if not close(answer["share above"], want["share above"]):
        return ("the share is off: count the cells with a delta above 0 (ours worse) among those that "
                "have a paper value, and divide.")
    return None


ex_6_2 = Exercise("6.2", '`{"table": ..., "dataset": ..., "method": ..., "action": ..., "delta": ..., '
                  '"share above": ...}`', _expected_6_2, _judge_6_2,
                  "Now explain: is the furthest cell where our budget or data differ most from the "
                  "paper's, and what does the share say about the direction of the gaps?")


# ---------------------------------------------------------------- 07: the CMU gap
def _judge_7_1(answer, want):
    got = pd.DataFrame(answer)
    for column, what in (("first snapshot", "validation minus training MoF25 at each label's first iteration"),
                         ("last snapshot", "the same at each label's last iteration"),
                         ("growth", "the last snapshot's gap minus the first's")):
        if column not in got:
            raise KeyError(f"no column {column!r}")
        hint = _table_hint(got[column], want[column], what + " (action `average`).")
        if hint:
            return f"`{column}`: {hint}"
    return None


ex_7_1 = Exercise("7.1", "a DataFrame indexed by configuration `label`, with columns `first snapshot`, "
                  "`last snapshot` and `growth`",
                  lambda curves: _solutions("ex07_cmu_gap").generalization_gap(curves), _judge_7_1,
                  "Now explain: which configuration over-fits, and does its gap grow for as long as "
                  "it trains?")


def _judge_7_2(answer, want):
    for key, what in (("every column", "the file's MoF on every column: `euler_errors(...)` with no `dims`"),
                      ("first 96", "`dims=np.arange(96)`: the columns the official loader reads"),
                      ("the rest", "the remaining columns alone, 96 to the last")):
        if not close(answer[key], want[key]):
            return f"`{key}` is off: {what}, then the mean over windows and frames."
    if not float(answer["largest residual"]) < 1e-9:
        return ("the squares do not add up: compare e_all^2 with e_96^2 + e_rest^2 window by window and "
                "frame by frame (the (W, T) arrays), before any mean.")
    return None


ex_7_2 = Exercise("7.2", '`{"every column": ..., "first 96": ..., "the rest": ..., "largest residual": ...}` '
                  "(one file's MoF on each set of columns; the largest |e_all^2 - e_96^2 - e_rest^2|)",
                  lambda path: _solutions("ex07_cmu_gap").split_columns(path), _judge_7_2,
                  "Now explain: why is the MoF on every column below the sum of the other two, and "
                  "how much of the CMU gap to the paper could the scored dims explain, at most?")


# ---------------------------------------------------------------- 08: the baselines
def _label(choice) -> str:
    from skelrepro.models.nearest import Choice
    if isinstance(choice, Choice):
        return choice.label()
    if isinstance(choice, tuple):
        return Choice(*choice).label()
    return str(choice)


def _judge_8_1(answer, want):
    if _label(answer["validation choice"]) != want["validation choice"]:
        return ("the validation choice is off: score each (k, match) of the grid on the validation "
                "files and take the lowest average MoF.")
    if not close(answer["its test MoF"], want["its test MoF"]):
        return "the validation choice's test MoF is off: the average over the actions of its `srnn8` MoF25."
    if not close(answer["its test MoF (optimistic)"], want["its test MoF (optimistic)"]):
        return "the optimistic number is the lowest average test MoF over the whole grid."
    return None


ex_8_1 = Exercise("8.1", '`{"validation choice": (k, match), "its test MoF": ..., "test choice": '
                  '(k, match), "its test MoF (optimistic)": ...}`',
                  lambda ctx, dataset="h36m": _solutions("ex08_baselines").choose_on_test(ctx, dataset),
                  _judge_8_1, "Now explain: why is the optimistic number never a result, even "
                  "when the two choices agree?")


def _judge_8_2(answer, want):
    if not abs(float(answer)) < 1e-9:
        return ("the first 10 of 25 frames differ from a 10-frame rollout: is your stand-in autoregressive "
                "(each predicted frame fed back as the next input), and do both start from the same window?")
    return None


ex_8_2 = Exercise("8.2", "a float (the largest |first 10 of 25 - a 10-frame rollout|)",
                  lambda: _solutions("ex08_baselines").short_from_long(
                      np.random.default_rng(0).normal(size=(3, 50, 4))), _judge_8_2, "Now explain: which kind of predictor would break this, "
                  "and what would CSS's short-term rows then need?")


# ---------------------------------------------------------------- 09: the baselines under noise
def _judge_9_1(answer, want):
    keys = ["noise", "method"]
    return _table_hint(_series(answer, keys, "MoF25"), want.set_index(keys)["MoF25"],
                       "score each method with `evaluate(..., noise_std=level)` on `srnn8` and "
                       "average the MoF25 over the actions.")


ex_9_1 = Exercise("9.1", "a DataFrame with columns `noise`, `method` (\"nearest neighbour\", "
                  "\"zero-velocity\") and `MoF25`",
                  lambda ctx, dataset="h36m": _solutions("ex09_baselines_noise").degradation(ctx, dataset),
                  _judge_9_1, "Now explain: why does matching on noisy frames suffer more, or less, "
                  "than repeating the last one?")


def _judge_9_2(answer, want):
    measured, computed = (float(x) for x in answer)
    if not close(computed, want[1]):
        return ("the computed value is off: the std of dim i in the data's units is std x the data's "
                "std of dim i; average over the used dims only.")
    if not close(measured, computed, rel=0.02):
        return ("your measured value is not within 2% of the computed one: draw many frames of "
                "normalized noise, unnormalize, and take each used dim's std.")
    return None


ex_9_2 = Exercise("9.2", "a pair (measured, computed): the noise's mean std over the used dims, "
                  "in the data's units", lambda ctx, dataset="h36m", action="walking":
                  _solutions("ex09_baselines_noise").noise_in_radians(ctx, dataset, action),
                  _judge_9_2, "Now explain: on which joints is 0.1 a small angle, and on which a large one?")


EXERCISES: Mapping[str, Exercise] = {e.name: e for e in (
    ex_1_1, ex_1_2, ex_2_1, ex_2_2, ex_3_1, ex_3_2, ex_4_1, ex_4_2, ex_5_1, ex_5_2,
    ex_6_1, ex_6_2, ex_7_1, ex_7_2, ex_8_1, ex_8_2, ex_9_1, ex_9_2)}
