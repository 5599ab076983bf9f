"""The paper's tables, reproduced in shape on `bench.fields.random_field`.

- Table 1: VG vs ESOVG (rho = 14) vs IESOVG per N: median one-shot time (all preparation included), path
  length, improvement rate over VG, obstacles used, rounds.
- Table 2 (rho sweep) and Table 3 (step sweep): IESOVG with other starting angles and widenings.
- Completeness: many random fields; every path found, feasible (checked with shapely), IESOVG == VG, and
  on some fields also equal to extremitypathfinder's answer (an independent implementation).

ESOVG may refuse with `planner.NoPathError` when its pruned path would meet a left-out obstacle; that is
shown as "no path", never as a crash.
"""

from __future__ import annotations

from collections.abc import Sequence

import planner
from bench.check import FieldIndex, same_length
from bench.fields import Field, paper_side_m, random_field
from bench.peers import NoPath, extremitypathfinder_solver
from bench.report import Section, factor, ms, table
from bench.timing import Group, Growth, Outcome, alternate

EXACT_RTOL = 1e-9
MARGIN_M = 5.0  # the margin column: ArduPilot's OA_MARGIN_MAX default, as every live route plans
CORNER_ERROR_M = 0.05  # waypoints within 5 cm beyond the margin (1 % of it, as the polygonal inflation)
MARGIN = f"IESOVG {MARGIN_M:g} m"


def _plan(field: Field, method: str, **options: float):
    return lambda: planner.plan(field.start, field.goal, field.obstacles, method=method, **options)


def _length(outcome: Outcome) -> float | None:
    result = outcome.result
    return result.length if isinstance(result, planner.Plan) else None


def _describe(outcome: Outcome, vg: float | None) -> tuple[str, str]:
    """(length cell, obstacles/rounds cell) for one method's answer."""
    result = outcome.result
    if outcome.note and result is None:
        return outcome.note, "–"
    if isinstance(result, planner.NoPathError):
        return "no path", "–"
    if not isinstance(result, planner.Plan):
        return "–", "–"
    mark = "" if vg is None or same_length(result.length, vg, EXACT_RTOL) else " (≠ VG)"
    return f"{result.length:.3f}{mark}", f"{result.obstacles_used} / {result.iterations}"


def _time(outcome: Outcome) -> str:
    """The median in ms, marked when it rests on one run; the reason when the call was skipped."""
    if not outcome.seconds:
        return outcome.note or "–"
    return ms(outcome.median_s) + (" (1 run)" if len(outcome.seconds) == 1 else "")


def _improvement(vg: float | None, other: float | None) -> str:
    if vg is None or other is None or vg <= 0:
        return "–"
    return f"{100.0 * (vg - other) / vg:.1f}"


def _feasible(field: Field, result: object) -> bool:
    if not isinstance(result, planner.Plan):
        return True
    return FieldIndex(field).feasible(result.waypoints, field.start, field.goal)


def _density(n: int) -> str:
    """The obstacle density of the paper field of n obstacles: sizes predict each other's time only
    at one density (N = 500 is denser than N = 200 and N >= 1000, and much slower with a margin)."""
    return f"{n / (paper_side_m(n) / 1000.0) ** 2:g} per km²"


def main_table(sizes: Sequence[int], *, runs: int, growth: Growth) -> Section:
    """Table 1: VG, ESOVG (rho = 14) and IESOVG on the paper's random fields."""
    rows, data = [], {}
    fields = [random_field(n) for n in sizes]
    groups = [
        Group(
            field.n,
            {
                "VG": _plan(field, "vg"),
                "ESOVG": _plan(field, "esovg", rho=14.0),
                "IESOVG": _plan(field, "iesovg", rho=14.0, rho_step=8.0),
                MARGIN: _plan(field, "iesovg", margin=MARGIN_M, corner_error=CORNER_ERROR_M),
            },
            series=_density(field.n),
        )
        for field in fields
    ]
    results = alternate(groups, runs=runs, growth=growth, expected=(planner.NoPathError,))
    for n, field, got in zip(sizes, fields, results, strict=True):
        vg = _length(got["VG"])
        es_length, es_used = _describe(got["ESOVG"], vg)
        ie_length, ie_used = _describe(got["IESOVG"], vg)
        feasible = all(_feasible(field, o.result) for o in got.values())
        rows.append(
            (
                n,
                field.vertices,
                _time(got["VG"]),
                _time(got["ESOVG"]),
                _time(got["IESOVG"]),
                _describe(got["VG"], None)[0],
                es_length,
                ie_length,
                _improvement(got["VG"].median_s, got["ESOVG"].median_s),
                _improvement(got["VG"].median_s, got["IESOVG"].median_s),
                es_used,
                ie_used,
                _time(got[MARGIN]),
                factor(got[MARGIN].median_s, got["IESOVG"].median_s),
                "yes" if feasible else "**NO**",
            )
        )
        data[str(n)] = {
            name: {"median_s": o.median_s, "runs": len(o.seconds), "length": _length(o), "note": o.note}
            for name, o in got.items()
        } | {"feasible": feasible}
    headers = (
        "N",
        "vertices",
        "VG ms",
        "ESOVG ms",
        "IESOVG ms",
        "VG length m",
        "ESOVG length m",
        "IESOVG length m",
        "ESOVG improvement %",
        "IESOVG improvement %",
        "ESOVG obstacles / rounds",
        "IESOVG obstacles / rounds",
        f"{MARGIN} ms",
        f"{MARGIN_M:g} m ÷ 0 m",
        "feasible",
    )
    text = (
        f"Median of at least {runs} one-shot runs (`planner.plan`, all preparation included), methods "
        "alternating, each round visiting every N (so a burst of load from other work lands on one run of "
        "each size); calls of a few milliseconds get more runs. "
        "Improvement = time saved against VG. Obstacles = obstacles in the final search. "
        f"{MARGIN} = IESOVG keeping a {MARGIN_M:g} m margin with exact clearance "
        f"(`corner_error={CORNER_ERROR_M:g}`), timed in the same rounds; its ratio is against IESOVG "
        "at 0 m.\n\n" + table(headers, rows)
    )
    return Section("Table 1: VG vs ESOVG (rho = 14) vs IESOVG", text, data)


def sweep(
    fields: Sequence[Field], *, runs: int, growth: Growth, parameter: str, values: Sequence[float]
) -> Section:
    """Table 2 (parameter "rho", step 8) or Table 3 (parameter "rho_step", rho 14) for IESOVG.

    On the paper's fields one round nearly always suffices, so the step never shows; the profiles add
    fields where the rhombus must widen (a denser paper field, a slalom).
    """
    rows, data = [], {}
    options = {v: {"rho": 14.0, "rho_step": 8.0} | {parameter: float(v)} for v in values}
    groups = [
        Group(field.n, {f"{parameter}={v:g}": _plan(field, "iesovg", **options[v]) for v in values})
        for field in fields
    ]
    results = alternate(groups, runs=runs, growth=growth, expected=(planner.NoPathError,))
    for field, got in zip(fields, results, strict=True):
        vg = planner.plan(field.start, field.goal, field.obstacles, method="vg").length
        for v in values:
            o = got[f"{parameter}={v:g}"]
            result = o.result
            exact = isinstance(result, planner.Plan) and same_length(result.length, vg, EXACT_RTOL)
            rounds = result.iterations if isinstance(result, planner.Plan) else "–"
            final = f"{result.rho:g}" if isinstance(result, planner.Plan) and result.rho is not None else "–"
            used = result.obstacles_used if isinstance(result, planner.Plan) else "–"
            rows.append((field.name, f"{v:g}", _time(o), rounds, final, used, "yes" if exact else "**NO**"))
            data[f"{field.name}/{v:g}"] = {"median_s": o.median_s, "rounds": rounds, "exact": exact}
    label = "rho" if parameter == "rho" else "step"
    fixed = "step 8" if parameter == "rho" else "rho 14"
    headers = ("field", f"{label} °", "IESOVG ms", "rounds", "final rho °", "obstacles used", "length == VG")
    title = f"Table {2 if parameter == 'rho' else 3}: IESOVG {label} sweep ({fixed})"
    return Section(
        title,
        f"Median of at least {runs} one-shot runs, values alternating; each round visits every field.\n\n"
        + table(headers, rows),
        data,
    )


def completeness(count: int, n: int, *, oracle_fields: int) -> Section:
    """Every method on `count` random fields of n obstacles: found, feasible, exact; extremitypathfinder
    as an independent oracle on the first `oracle_fields` of them."""
    tally = {m: {"found": 0, "feasible": 0, "exact": 0, "no path": 0} for m in ("vg", "esovg", "iesovg")}
    oracle_agree, problems = 0, []
    oracle = extremitypathfinder_solver()
    for seed in range(count):
        field = random_field(n, seed=seed)
        index = FieldIndex(field)
        answers = {}
        for method in tally:
            try:
                answers[method] = planner.plan(field.start, field.goal, field.obstacles, method=method)
            except planner.NoPathError as exc:
                tally[method]["no path"] += 1
                if method != "esovg":
                    problems.append(f"seed {seed} {method}: no path ({exc.reason})")
        vg = answers.get("vg")
        for method, result in answers.items():
            tally[method]["found"] += 1
            ok = index.feasible(result.waypoints, field.start, field.goal)
            tally[method]["feasible"] += ok
            exact = vg is not None and same_length(result.length, vg.length, EXACT_RTOL)
            tally[method]["exact"] += exact
            if not ok or (method != "esovg" and not exact):
                problems.append(f"seed {seed} {method}: feasible={ok} length={result.length!r}")
        if seed < oracle_fields and vg is not None:
            try:
                _, length = oracle.prepare(field)(field.start, field.goal)
            except NoPath as exc:
                problems.append(f"seed {seed}: extremitypathfinder {exc}")
                continue
            if same_length(length, vg.length):
                oracle_agree += 1
            else:
                problems.append(f"seed {seed}: VG {vg.length!r} vs extremitypathfinder {length!r}")
    rows = [
        (m.upper(), f"{t['found']} / {count}", t["no path"], t["feasible"], t["exact"])
        for m, t in tally.items()
    ]
    text = (
        f"{count} random fields with {n} obstacles (seeds 0–{count - 1}); every leg checked against every "
        'obstacle with shapely. ESOVG\'s "no path" is its refusal of an unsafe pruned path.\n\n'
        + table(("method", "paths found", "no path", "feasible", "length == VG (1e-9)"), rows)
        + f"\n\nIndependent oracle: extremitypathfinder agrees with VG (1e-6) on {oracle_agree} of "
        f"{min(oracle_fields, count)} fields."
        + ("\n\nProblems:\n" + "\n".join(f"- {p}" for p in problems) if problems else "")
    )
    data = {
        "tally": tally,
        "oracle_agree": oracle_agree,
        "oracle_fields": min(oracle_fields, count),
        "problems": problems,
    }
    return Section(f"Completeness: {count} random fields, N = {n}", text, data)
