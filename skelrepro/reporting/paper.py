"""The published numbers, once, as data (docs/protocol.md#the-papers-tables), so every table can show them.

Values are Euler-angle errors in radians. ``lookup`` returns None where the paper has no
number. Action columns follow specs.H36M_ACTIONS / specs.CMU_ACTIONS order, which is the
papers' column order.
"""
from __future__ import annotations

from skelrepro.data.specs import CMU_ACTIONS, H36M_ACTIONS

SOURCES = {
    "table1a": "Guo & Choi 2019, Table 1(a) (long-term MoF, 25 frames)",
    "table1b": "Guo & Choi 2019, Table 1(b) (short-term MoF, 10 frames)",
    "table2": "Guo & Choi 2019, Table 2",
    "zero_velocity": "Martinez et al. 2017, Table 1 (zero-velocity row)",
    "table3": "Guo & Choi 2019, Table 3 (long-term MoF averaged over all 15 / 8 actions)",
    "table4": "Guo & Choi 2019, Table 4 (long-term MoF averaged over all actions, noisy train and test)",
    "table5": "Guo & Choi 2019, Table 5 (short-term MoF, components trained independently)",
    "table6": "Guo & Choi 2019, Table 6 (short-term MoF averaged over all actions, Skel-TNet ablation)",
}

# method: per-action values in column order, then "average", "std"
_T1A = {
    "h36m": {
        "RRNN": "0.97 1.10 1.30 1.33 1.60 1.98 1.67 1.89 1.71 1.52 1.90 1.31 1.60 1.70 1.07 1.51 0.32",
        "CSS": "0.71 0.78 0.99 1.27 1.00 1.47 1.53 1.75 1.44 1.21 1.33 0.91 1.55 1.45 0.83 1.22 0.32",
        "SkelNet": "0.69 0.77 0.96 1.21 0.96 1.46 1.50 1.56 1.41 1.14 1.24 0.84 1.57 1.52 0.78 1.17 0.32",
        "Skel-TNet": "0.70 0.77 0.95 1.22 0.96 1.47 1.52 1.58 1.44 1.17 1.26 0.85 1.51 1.52 0.80 1.18 0.32",
    },
    "cmu": {
        "CSS": "0.56 0.48 1.04 0.79 1.54 0.86 1.55 0.65 0.93 0.42",
        "SkelNet": "0.51 0.57 0.99 0.74 1.50 0.79 1.54 0.41 0.88 0.43",
        "Skel-TNet": "0.53 0.59 0.99 0.76 1.52 0.81 1.59 0.43 0.90 0.44",
    },
}
_T1B = {
    "h36m": {
        "RRNN": "0.51 0.61 0.77 0.91 1.06 1.20 1.28 1.31 1.08 0.94 1.11 0.82 1.02 1.04 0.75 0.97 0.23",
        "CSS": "0.49 0.44 0.63 0.73 0.65 1.00 1.17 0.95 0.92 0.76 0.83 0.57 0.82 0.99 0.53 0.77 0.21",
        "SkelNet": "0.49 0.46 0.60 0.70 0.62 1.03 1.21 0.77 0.89 0.76 0.80 0.56 0.85 1.00 0.51 0.76 0.21",
        "Skel-TNet": "0.48 0.41 0.61 0.70 0.62 1.00 1.19 0.76 0.86 0.75 0.80 0.57 0.81 0.96 0.50 0.73 0.21",
    },
    "cmu": {
        "CSS": "0.41 0.46 0.60 0.63 0.86 0.51 0.90 0.58 0.61 0.18",
        "SkelNet": "0.34 0.56 0.57 0.55 0.84 0.55 0.96 0.38 0.60 0.21",
        "Skel-TNet": "0.36 0.52 0.54 0.48 0.81 0.51 0.90 0.32 0.55 0.21",
    },
}
# method: {action: "80 160 240 320 400" with - for not reported}
_T2 = {
    "RRNN": {"eating": "0.29 0.52 0.67 0.87 1.10", "smoking": "0.36 0.67 0.97 1.18 1.27",
             "discussion": "0.41 0.90 1.14 1.31 1.40"},
    "CSS": {"eating": "0.23 0.37 0.47 0.57 0.71", "smoking": "0.26 0.48 0.74 0.95 0.96",
            "discussion": "0.31 0.66 0.88 0.96 1.05"},
    "SkelNet": {"eating": "0.23 0.39 0.50 0.58 0.71", "smoking": "0.26 0.47 0.70 0.91 0.89",
                "discussion": "0.29 0.62 0.88 0.89 1.00"},
    "Skel-TNet": {"eating": "0.21 0.34 0.43 0.55 0.70", "smoking": "0.25 0.46 0.71 0.91 0.90",
                  "discussion": "0.30 0.64 0.86 0.90 0.99"},
}
_ZV = {"walking": "0.39 0.68 0.99 1.15", "eating": "0.27 0.48 0.73 0.86",
       "smoking": "0.26 0.48 0.97 0.95", "discussion": "0.31 0.67 0.94 1.04"}

# Table 3: variant -> (H3.6M, CMU) averages; labels as in plan.TABLE3
_T3 = {
    "full": (1.17, 0.89), "w long prior": (1.19, 0.87), "w tanh": (1.19, 0.92),
    "w/o residual connection": (2.48, 1.77), "w/o branches": (1.23, 0.94),
    "w/o branches, w/o LReLUs": (1.47, 1.08), "w/o branches, w/o LReLUs, w/o dropout": (1.53, 1.16),
    "SkelNet UD": (1.19, 0.93), "SkelNet LR": (1.21, 0.94),
}
# Table 4: method -> {dataset: values at noise 0.1 / 0.3 / 0.5}; the CMU pair of values per
# column is assigned CSS then SkelNet (the extraction is ambiguous there: docs/protocol.md#the-papers-tables)
_T4 = {
    "RRNN": {"h36m": (1.65, 1.74, 1.87)},
    "CSS": {"h36m": (1.26, 1.50, 1.82), "cmu": (1.03, 1.21, 1.50)},
    "SkelNet": {"h36m": (1.24, 1.50, 1.80), "cmu": (0.93, 1.15, 1.41)},
}
# Table 5: method -> {dataset: {action: value}}. The extraction detached the H3.6M "Walk"
# column (placed by SkelNet's Table 1b walking value) and labels a CMU column "Run" whose
# SkelNet value (0.49) matches no Table 1b entry: we read it as running, with that doubt
_T5 = {
    "SkelNet": {"h36m": {"walking": 0.49, "eating": 0.46, "discussion": 0.70, "average": 0.76},
                "cmu": {"running": 0.49, "basketball_signal": 0.38, "soccer": 0.48, "average": 0.60}},
    "C-RNN": {"h36m": {"walking": 0.55, "eating": 0.41, "discussion": 0.70, "average": 0.76},
              "cmu": {"running": 0.59, "basketball_signal": 0.27, "soccer": 0.52, "average": 0.59}},
    "C-RNN (sampling-based loss)": {
        "h36m": {"walking": 0.56, "eating": 0.45, "discussion": 0.85, "average": 0.79},
        "cmu": {"running": 0.59, "basketball_signal": 0.33, "soccer": 0.64, "average": 0.63}},
}
# Table 6: row -> (H3.6M, CMU) averages
_T6 = {
    "Skel-TNet": (0.73, 0.55), "w/o T": (0.78, 0.60), "w/o S": (0.79, 0.59), "w/o M": (0.80, 0.62),
    "trained jointly (1)": (0.82, 0.69), "trained jointly (2)": (0.83, 0.67),
}
T4_PARAMETERS = {"RRNN": "≈0.5m", "CSS": "≈9m", "SkelNet": "≈0.3m"}

_ACTIONS = {"h36m": H36M_ACTIONS, "cmu": CMU_ACTIONS}


def _mof_table(table: dict, metric: str) -> dict:
    out = {}
    for dataset, methods in table.items():
        for method, text in methods.items():
            values = [float(v) for v in text.split()]
            names = list(_ACTIONS[dataset]) + ["average", "std"]
            for action, value in zip(names, values, strict=True):
                out[(dataset, method, action, metric)] = value
    return out


def _horizon_table(table: dict, metrics: tuple[str, ...], dataset: str = "h36m") -> dict:
    out = {}
    for method, actions in table.items():
        for action, text in actions.items():
            for metric, v in zip(metrics, text.split(), strict=True):
                if v != "-":
                    out[(dataset, method, action, metric)] = float(v)
    return out


PAPER = {
    "table1a": _mof_table(_T1A, "MoF25"),
    "table1b": _mof_table(_T1B, "MoF10"),
    "table2": _horizon_table(_T2, ("80ms", "160ms", "240ms", "320ms", "400ms")),
    "zero_velocity": _horizon_table({"zero-velocity": _ZV}, ("80ms", "160ms", "320ms", "400ms")),
    "table3": {(d, label, "average", "MoF25"): v for label, pair in _T3.items()
               for d, v in zip(("h36m", "cmu"), pair)},
    "table4": {(d, method, "average", f"noise {level}"): v for method, by in _T4.items()
               for d, values in by.items() for level, v in zip((0.1, 0.3, 0.5), values)},
    "table5": {(d, method, a, "MoF10"): v for method, by in _T5.items()
               for d, actions in by.items() for a, v in actions.items()},
    "table6": {(d, label, "average", "MoF10"): v for label, pair in _T6.items()
               for d, v in zip(("h36m", "cmu"), pair)},
}


def lookup(table: str, dataset: str, method: str, action: str, metric: str) -> float | None:
    return PAPER.get(table, {}).get((dataset, method, action, metric))
