"""Two studies, point by point: did B change what A measured? (`sphbench compare A B`).

Points match on what was run: scene, code, variant, scheme, effects (and an effect
study's subset), n, threads and precision, each where both studies record it. Per
point, over the ok runs (fresh processes) of each study:

- **ratio** = median(B) / median(A) of ns per particle-step: above 1, B is slower;
- **the interval**: the Hodges-Lehmann estimate of the ratio, exp(median of all
  log b_j - log a_i), with its distribution-free confidence interval from the exact
  null distribution of the Mann-Whitney U (Hollander & Wolfe, Nonparametric
  Statistical Methods, ch. 4): valid for any two continuous samples that differ by a
  shift in log time, at the coverage stated (the nearest the discrete U allows at or
  above 95%), and none at all where the samples are too few for it;
- **p**: the two-sided Mann-Whitney U test of no change (scipy, exact for small
  samples), as pyperf's compare_to decides significance;
- **verdict**: `slower` where p < alpha and the ratio exceeds 1 + threshold, `faster`
  where p < alpha and the ratio is below 1 / (1 + threshold), else `no change` (within
  the threshold, or not significant: the reason column says which).

An A/B study (`sphbench ab`) runs its two builds in pairs, one repetition of each side
back to back, so a slow spell of the machine falls on both runs of a pair. There the
test is paired (`compare_sides`): the per-repetition log ratios d_i = log(b_i / a_i), the
Hodges-Lehmann estimate exp(median of the Walsh averages (d_i + d_j) / 2, i <= j), its
interval from the exact null distribution of the Wilcoxon signed-rank statistic
(Hollander & Wolfe, ch. 3), and the two-sided signed-rank p (scipy, exact for small
samples); the ratio is then that estimate, not the ratio of the medians. A pair whose two runs both passed counts; with 5 pairs the smallest p is
2 / 2^5 = 0.0625, so an A/B study needs 6 or more repetitions for any verdict.

Nothing here runs anything."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
import pandas as pd

from harness.analysis.load import load_check
from harness.errors import HarnessInputError
from harness.study import Study, study_status

MEASURE = "ns_per_particle_step"
MATCH_KEYS = ("scene", "code", "variant", "scheme", "effects", "effect_set", "n", "threads", "precision")
DEFAULT_THRESHOLD = 0.05
ALPHA = 0.05
CONFIDENCE = 0.95
# Beyond this many pairs the exact U distribution is replaced by its normal approximation.
EXACT_LIMIT = 2500
COLUMNS = [*MATCH_KEYS, "samples_a", "samples_b", "median_a", "median_b", "ratio", "hl_ratio", "low", "high",
           "coverage", "p_value", "verdict", "reason"]


@lru_cache(maxsize=None)
def u_null_counts(m: int, n: int) -> tuple[int, ...]:
    """How many of the C(m + n, m) equally likely arrangements of two samples give each
    U = 0 .. m n (no ties): c(m, n, u) = c(m - 1, n, u - n) + c(m, n - 1, u)."""
    if m == 0 or n == 0:
        return (1,)
    shorter, longer = u_null_counts(m - 1, n), u_null_counts(m, n - 1)
    counts = [0] * (m * n + 1)
    for u, count in enumerate(longer):
        counts[u] += count
    for u, count in enumerate(shorter):
        counts[u + n] += count
    return tuple(counts)


def _interval_rank(m: int, n: int, confidence: float) -> tuple[int, float] | None:
    """The rank k of the interval [d_(k), d_(mn + 1 - k)] of the sorted pairwise differences
    (1-based) and its coverage 1 - 2 P(U <= k - 1) under no shift: the largest k whose
    coverage is at least `confidence`; None where even k = 1, the full range, covers less."""
    tail = (1 - confidence) / 2
    if m * n <= EXACT_LIMIT:
        counts = np.array(u_null_counts(m, n), dtype=float)
        cdf = np.cumsum(counts) / counts.sum()  # cdf[u] = P(U <= u)
        if cdf[0] > tail:
            return None
        k = 1
        while k < (m * n + 1) // 2 and cdf[k] <= tail:
            k += 1
        return k, float(1 - 2 * cdf[k - 1])
    # Hollander & Wolfe's large-sample rank: mn/2 - z sqrt(mn (m + n + 1) / 12).
    from scipy.stats import norm

    z = float(norm.ppf(1 - tail))
    k = max(1, int(math.floor(m * n / 2 - z * math.sqrt(m * n * (m + n + 1) / 12))))
    return k, confidence


@lru_cache(maxsize=None)
def signed_rank_null_counts(n: int) -> tuple[int, ...]:
    """How many of the 2^n equally likely sign patterns of n ranks give each signed-rank sum
    T+ = 0 .. n(n + 1)/2 (no ties): the subsets of {1..n} with each sum."""
    counts = [1]
    for rank in range(1, n + 1):
        grown = counts + [0] * rank
        for total, count in enumerate(counts):
            grown[total + rank] += count
        counts = grown
    return tuple(counts)


def _paired_rank(n: int, confidence: float) -> tuple[int, float] | None:
    """The rank k of the interval [w_(k), w_(M + 1 - k)] of the M = n(n + 1)/2 sorted Walsh
    averages and its coverage 1 - 2 P(T+ <= k - 1): the largest k with coverage at least
    `confidence`; None where even the full range covers less."""
    counts = np.array(signed_rank_null_counts(n), dtype=float)
    cdf = np.cumsum(counts) / counts.sum()
    tail = (1 - confidence) / 2
    if cdf[0] > tail:
        return None
    k = 1
    while k < len(counts) // 2 and cdf[k] <= tail:
        k += 1
    return k, float(1 - 2 * cdf[k - 1])


@dataclass(frozen=True)
class ShiftInterval:
    """B over A as a ratio: the Hodges-Lehmann estimate and its interval (NaN without one)."""

    ratio: float
    low: float
    high: float
    coverage: float


def hodges_lehmann_ratio(a: np.ndarray, b: np.ndarray, confidence: float = CONFIDENCE) -> ShiftInterval:
    """exp of the Hodges-Lehmann shift of log b against log a, with its Mann-Whitney interval."""
    logs_a, logs_b = np.log(np.asarray(a, dtype=float)), np.log(np.asarray(b, dtype=float))
    differences = np.sort((logs_b[None, :] - logs_a[:, None]).ravel())
    estimate = float(np.exp(np.median(differences)))
    rank = _interval_rank(len(logs_a), len(logs_b), confidence)
    if rank is None:
        return ShiftInterval(estimate, float("nan"), float("nan"), float("nan"))
    k, coverage = rank
    return ShiftInterval(estimate, float(np.exp(differences[k - 1])), float(np.exp(differences[-k])), coverage)


def paired_ratio(a: np.ndarray, b: np.ndarray, confidence: float = CONFIDENCE) -> ShiftInterval:
    """exp of the Hodges-Lehmann estimate of the paired log ratios log(b_i / a_i) (the median
    of their Walsh averages), with its signed-rank interval."""
    logs = np.log(np.asarray(b, dtype=float)) - np.log(np.asarray(a, dtype=float))
    i, j = np.triu_indices(len(logs))
    walsh = np.sort((logs[i] + logs[j]) / 2)
    estimate = float(np.exp(np.median(walsh))) if len(walsh) else float("nan")
    rank = _paired_rank(len(logs), confidence) if len(logs) else None
    if rank is None:
        return ShiftInterval(estimate, float("nan"), float("nan"), float("nan"))
    k, coverage = rank
    return ShiftInterval(estimate, float(np.exp(walsh[k - 1])), float(np.exp(walsh[-k])), coverage)


def signed_rank_p(a: np.ndarray, b: np.ndarray) -> float:
    """The two-sided Wilcoxon signed-rank p of no change between paired samples."""
    logs = np.log(np.asarray(b, dtype=float)) - np.log(np.asarray(a, dtype=float))
    if len(logs) == 0 or not np.any(logs):
        return 1.0 if len(logs) else float("nan")
    from scipy.stats import wilcoxon

    return float(wilcoxon(logs, alternative="two-sided").pvalue)


def verdict(ratio: float, p_value: float, threshold: float, alpha: float = ALPHA) -> tuple[str, str]:
    """faster, slower or no change, and why."""
    if not np.isfinite(p_value) or p_value >= alpha:
        return "no change", f"not significant (p = {p_value:.3g} >= {alpha:g})"
    if ratio > 1 + threshold:
        return "slower", f"significant, beyond +{threshold:.0%}"
    if ratio < 1 / (1 + threshold):
        return "faster", f"significant, beyond -{threshold:.0%}"
    return "no change", f"significant, within the {threshold:.0%} threshold"


def _keys(a: pd.DataFrame, b: pd.DataFrame) -> list[str]:
    return [key for key in MATCH_KEYS if key in a.columns and key in b.columns
            and (a[key].notna().any() or b[key].notna().any())]


def _ok(runs: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    if MEASURE not in runs.columns:
        return runs.iloc[0:0]
    ok = runs[(runs["status"] == "ok") & (pd.to_numeric(runs[MEASURE], errors="coerce") > 0)].copy()
    ok[MEASURE] = pd.to_numeric(ok[MEASURE], errors="coerce")
    for key in keys:
        numeric = pd.to_numeric(ok[key], errors="coerce")
        ok[key] = numeric if numeric.notna().all() else ok[key].fillna("").astype(str)
    return ok


def compare_runs(a: pd.DataFrame, b: pd.DataFrame, threshold: float = DEFAULT_THRESHOLD,
                 alpha: float = ALPHA, paired: bool = False) -> pd.DataFrame:
    """One row per point both studies ran (COLUMNS; keys neither records are left empty);
    `paired`: the runs pair by repetition (an A/B study), and the paired test is used."""
    from scipy.stats import mannwhitneyu

    keys = _keys(a, b)
    ok_a, ok_b = _ok(a, keys), _ok(b, keys)
    if not keys or ok_a.empty or ok_b.empty:
        return pd.DataFrame(columns=COLUMNS)
    groups_b = {key: group for key, group in ok_b.groupby(keys, sort=False)}
    records = []
    for key, group_a in ok_a.groupby(keys, sort=True):
        group_b = groups_b.get(key)
        if group_b is None:
            continue
        if paired:
            both = group_a.merge(group_b, on="repetition", suffixes=("_a", "_b"))
            group_a = both.rename(columns={f"{MEASURE}_a": MEASURE})
            group_b = both.rename(columns={f"{MEASURE}_b": MEASURE})
        samples_a, samples_b = group_a[MEASURE].to_numpy(float), group_b[MEASURE].to_numpy(float)
        if min(len(samples_a), len(samples_b)) == 0:
            continue
        ratio = float(np.median(samples_b) / np.median(samples_a))
        if paired:
            # The ratio is the pairs' own estimate, so that it sits inside its interval.
            shift, p_value = paired_ratio(samples_a, samples_b), signed_rank_p(samples_a, samples_b)
            ratio = shift.ratio
        else:
            shift = hodges_lehmann_ratio(samples_a, samples_b)
            p_value = float(mannwhitneyu(samples_b, samples_a, alternative="two-sided").pvalue)
        call, reason = verdict(ratio, p_value, threshold, alpha)
        point = dict(zip(keys, key if isinstance(key, tuple) else (key,)))
        records.append({**{name: point.get(name, "") for name in MATCH_KEYS},
                        "samples_a": len(samples_a), "samples_b": len(samples_b),
                        "median_a": float(np.median(samples_a)), "median_b": float(np.median(samples_b)),
                        "ratio": ratio, "hl_ratio": shift.ratio, "low": shift.low, "high": shift.high,
                        "coverage": shift.coverage, "p_value": p_value, "verdict": call, "reason": reason})
    return pd.DataFrame(records, columns=COLUMNS)


def _side(study: Study) -> dict[str, Any]:
    meta = study.meta
    build = meta.get("build") or {}
    return {"study": study.folder.name, "kind": meta.get("kind"),
            "cpu_model": (meta.get("machine") or {}).get("cpu_model"), "commit": meta.get("git_commit"),
            "dirty": meta.get("git_dirty"), "compiler": build.get("compiler"), "flags": build.get("flags"),
            "created": meta.get("created")}


@dataclass(frozen=True)
class Comparison:
    a: dict[str, Any]
    b: dict[str, Any]
    points: pd.DataFrame
    threshold: float
    notes: list[str] = field(default_factory=list)
    paired: bool = False  # the runs paired by repetition (an A/B study): the signed-rank test
    sides_are: str = "build"  # what A and B are: two builds (ab), or two variants of one study

    @property
    def regressions(self) -> pd.DataFrame:
        return self.points[self.points["verdict"] == "slower"]


def compare_studies(a: Study, b: Study, threshold: float = DEFAULT_THRESHOLD) -> Comparison:
    """The points both studies ran, compared; the notes say what makes the comparison weak:
    two machines, two builds, too few repetitions for a significant verdict."""
    points = compare_runs(a.runs, b.runs, threshold)
    side_a, side_b = _side(a), _side(b)
    notes = (_notes(side_a, side_b, points, paired=False) + _load_notes({"A": a.runs, "B": b.runs})
             + _status_notes({"A": a, "B": b}))
    return Comparison(side_a, side_b, points, threshold, notes)


def compare_sides(study: Study, threshold: float | None = None) -> Comparison:
    """An A/B study's two builds compared (`sphbench ab`): its base rows as A, its head rows as
    B, each named by its commit and build; at the study's own threshold unless one is given."""
    settings = study.meta.get("settings", {})
    threshold = float(settings.get("threshold", DEFAULT_THRESHOLD)) if threshold is None else threshold
    runs = study.runs
    sides = {name: runs[runs["side"] == name] if "side" in runs else runs.iloc[0:0] for name in ("base", "head")}
    named = {}
    for name, rows in sides.items():
        about = settings.get("sides", {}).get(name, {})
        builds = rows.reindex(columns=["build_compiler", "build_flags"]).dropna().drop_duplicates()
        first = builds.iloc[0] if not builds.empty else pd.Series({"build_compiler": None, "build_flags": None})
        named[name] = {"study": f"{study.folder.name} {name}", "kind": study.kind,
                       "cpu_model": (study.meta.get("machine") or {}).get("cpu_model"), "commit": about.get("commit"),
                       "dirty": about.get("dirty"), "compiler": first["build_compiler"], "flags": first["build_flags"],
                       "created": study.meta.get("created")}
    points = compare_runs(sides["base"], sides["head"], threshold, paired=True)
    notes = (_notes(named["base"], named["head"], points, paired=True) + _load_notes({"the A/B study": runs})
             + _status_notes({"the A/B study": study}))
    return Comparison(named["base"], named["head"], points, threshold, notes, paired=True)


def compare_variants(study: Study, variant_a: str, variant_b: str,
                     threshold: float = DEFAULT_THRESHOLD) -> Comparison:
    """Two variants of one study, point by point: variant A's runs as A, B's as B, matched on
    every other key. Every study runs its repetitions as rounds, each running every variant of
    a point in turn (its plan's outer loop), so the runs pair by repetition and take the
    signed-rank test, as `ab`'s do; HarnessInputError where the study lacks a variant."""
    runs = study.runs
    present = sorted(set(runs["variant"].dropna().astype(str))) if "variant" in runs else []
    missing = [name for name in (variant_a, variant_b) if name not in present]
    if missing:
        raise HarnessInputError(f"{study.folder.name} has no runs of variant {', '.join(map(repr, missing))} (it "
                                f"ran: {', '.join(present) or 'none'})")
    if variant_a == variant_b:
        raise HarnessInputError(f"--variants names {variant_a!r} twice: give two variants, A then B")
    sides = {name: runs[runs["variant"].astype(str) == name].drop(columns=["variant"])
             for name in (variant_a, variant_b)}
    paired = "repetition" in runs.columns
    points = compare_runs(sides[variant_a], sides[variant_b], threshold, paired=paired)
    points["variant"] = f"{variant_b} / {variant_a}"
    side = _side(study)
    named = {name: {**side, "study": f"{study.folder.name} {name}"} for name in (variant_a, variant_b)}
    notes = (_notes(named[variant_a], named[variant_b], points, paired=paired) + _load_notes({"the study": runs})
             + _status_notes({"the study": study}))
    return Comparison(named[variant_a], named[variant_b], points, threshold, notes, paired=paired,
                      sides_are="variant")


def _status_notes(studies: dict[str, Study]) -> list[str]:
    """A note for each study that did not complete and succeed: its points are what it reached."""
    return [f"{name} ({study.folder.name}) was {status}: the points are those it reached"
            for name, study in studies.items() if (status := study_status(study.meta, len(study.runs)))]


def _load_notes(runs: dict[str, pd.DataFrame]) -> list[str]:
    """A note for each side measured under load: its verdicts are not findings."""
    notes = []
    for name, rows in runs.items():
        check = load_check(rows) if "threads" in rows else None
        if check is not None and check.busy:
            notes.append(f"measured under load: {check.busy} of {check.total} runs of {name} shared the machine "
                         "(the report's load check), so these verdicts are not findings; rerun on a quiet machine "
                         "(--wait-quiet)")
    return notes


def smallest_p(count_a: int, count_b: int, paired: bool) -> float:
    """The smallest two-sided p the test can give for these sample counts, without ties: the
    signed-rank test's 2 / 2^n over n pairs, Mann-Whitney's 2 / C(m + n, m) (all of one side
    below all of the other); 1 where a side is empty."""
    if min(count_a, count_b) < 1:
        return 1.0
    return min(1.0, 2 / 2 ** count_a if paired else 2 / math.comb(count_a + count_b, count_a))


def _notes(side_a: dict[str, Any], side_b: dict[str, Any], points: pd.DataFrame, paired: bool) -> list[str]:
    notes = []
    if side_a["cpu_model"] != side_b["cpu_model"]:
        notes.append(f"two machines: A ran on {side_a['cpu_model']}, B on {side_b['cpu_model']}; a ratio "
                     "then measures the machines as much as the code")
    if (side_a["compiler"], side_a["flags"]) != (side_b["compiler"], side_b["flags"]):
        notes.append(f"two builds: A {side_a['compiler']} {side_a['flags']}, B {side_b['compiler']} {side_b['flags']}")
    if side_a["kind"] != side_b["kind"]:
        notes.append(f"two kinds of study: A {side_a['kind']}, B {side_b['kind']}")
    if not points.empty:
        test = "signed-rank test of the pairs" if paired else "Mann-Whitney test"
        counts = list(zip(points["samples_a"].astype(int), points["samples_b"].astype(int)))
        reach = [smallest_p(count_a, count_b, paired) for count_a, count_b in counts]
        short = [(count, p_min) for count, p_min in zip(counts, reach) if p_min >= ALPHA]
        if short:
            (count_a, count_b), p_min = min(short, key=lambda item: item[1])
            runs = f"{count_a} pairs" if paired else f"{count_a} runs of A against {count_b} of B"
            which = ("no verdict can be significant" if len(short) == len(counts) else
                     f"the verdicts of those {len(short)} of {len(counts)} points are no change")
            notes.append(f"{len(short)} of {len(counts)} points have too few runs for the {test} to reach "
                         f"p < {ALPHA:g} (at best {runs}: its smallest p is {p_min:.3g}), so {which}")
        if points["low"].isna().any():
            notes.append("some points have too few repetitions for a 95% interval (NaN)")
    return notes
