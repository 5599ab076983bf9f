"""The headline figures: collected from the sections, judged against the planner issue's speed targets,
and rendered for bench/results/summary.md, the chart and the README's Performance section."""

from __future__ import annotations

import datetime
import math
import statistics
from collections.abc import Sequence

from bench.report import Section, factor, ms, ratio, replace_readme_section, table

PROVENANCE = (
    "Figures from one run of `python -m bench` (`make bench`) on the machine described in machine.md; "
    "other work shared its 2 cores during the run, so read ratios measured in the same run rather than "
    "absolute times."
)
HEADINGS = {
    "machine.md": "Benchmark machine",
    "paper.md": "The paper's tables, reproduced",
    "peers.md": "Our planner against pyvisgraph and extremitypathfinder",
}
TABLE1 = "Table 1"
RANDOM_RACE = "Peers on the paper's fields"
HARD_RACE = "Peers on hard fields"
COMPLETENESS = "Completeness"
MARGIN = "Margin"
LINEAR_SLOPE = 1.25
MARGIN_FACTOR = 1.5  # margin 5 m one-shot at most this times margin 0
PER_QUERY_FACTOR = (
    2.0  # prepared-map slalom: IESOVG per query at least this much faster than extremitypathfinder
)
OURS_5M = "IESOVG 5 m"


def collect(sections: Sequence[Section], profile: str, runs: int, elapsed_s: float) -> dict:
    """Everything the README and summary.md need, as plain JSON-able data."""

    def data(prefix: str) -> dict:
        return next((s.data for s in sections if s.title.startswith(prefix)), {})

    figures = {
        "profile": profile,
        "runs": runs,
        "elapsed_s": round(elapsed_s, 1),
        "date_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M"),
        "machine": data("Machine"),
        "paper": data(TABLE1),
        "random_race": data(RANDOM_RACE),
        "hard_race": data(HARD_RACE),
        "completeness": data(COMPLETENESS),
        "margin": data(MARGIN),
        "markdown": {s.title: s.markdown for s in sections},
    }
    figures["targets"] = targets(figures)
    return figures


def _get(tree: dict, *keys: str) -> float | None:
    for key in keys:
        if not isinstance(tree, dict) or key not in tree:
            return None
        tree = tree[key]
    return tree if isinstance(tree, int | float) else None


def slope(points: Sequence[tuple[float, float]]) -> float | None:
    """Least-squares slope of log(time) against log(N): 1 is linear growth."""
    pts = [(math.log(n), math.log(t)) for n, t in points if t and t > 0]
    if len(pts) < 2:
        return None
    mx = sum(x for x, _ in pts) / len(pts)
    my = sum(y for _, y in pts) / len(pts)
    den = sum((x - mx) ** 2 for x, _ in pts)
    return sum((x - mx) * (y - my) for x, y in pts) / den if den else None


def _verdict(value: float | None, ok: bool) -> str:
    return "not measured" if value is None else ("met" if ok else "**not met**")


def targets(figures: dict) -> list[dict[str, str]]:
    """The planner issue's speed targets, each with the measured figure and met / not met."""
    paper, race, hard = figures["paper"], figures["random_race"], figures["hard_race"]
    rows = []
    for n, limit in (("200", 0.020), ("1000", 0.100)):
        t = _get(paper, n, "IESOVG", "median_s")
        rows.append(
            {
                "target": f"IESOVG one-shot at N = {n} ≤ {limit * 1000:.0f} ms",
                "figure": f"{ms(t)} ms",
                "verdict": _verdict(t, t is not None and t <= limit),
            }
        )
    vg = _get(race, "200", "VG", "oneshot_s")
    pv = _get(race, "200", "pyvisgraph", "oneshot_s")
    speedup = pv / vg if vg and pv else None
    rows.append(
        {
            "target": "VG one-shot at N = 200 ≥ 20x faster than pyvisgraph",
            "figure": ratio(pv, vg),
            "verdict": _verdict(speedup, speedup is not None and speedup >= 20),
        }
    )
    # the same density: N = 200 in 1 km^2 and the larger squares from N = 1000 (N = 500 is denser)
    for label, key in (("", "IESOVG"), (" at a 5 m margin", OURS_5M)):
        growth = [
            (float(n), _get(paper, n, key, "median_s")) for n in paper if int(n) == 200 or int(n) >= 1000
        ]
        k = slope(growth)
        shown = ", ".join(n for n, _ in _ns(growth))
        rows.append(
            {
                "target": f"IESOVG time{label} grows about linearly with N (log-log slope ≤ {LINEAR_SLOPE}, "
                "at one density)",
                "figure": "–" if k is None else f"slope {k:.2f} over N = {shown}",
                "verdict": _verdict(k, k is not None and k <= LINEAR_SLOPE),
            }
        )
    rows += _margin_targets(figures.get("margin", {}))
    for name, entry in hard.items():
        ie = _get(entry, "IESOVG", "oneshot_s")
        ep = _get(entry, "extremitypathfinder", "oneshot_s")
        times = ep / ie if ie and ep else None
        rows.append(
            {
                "target": f"hard field {name}: IESOVG one-shot ≥ 10x faster than extremitypathfinder",
                "figure": ratio(ep, ie),
                "verdict": _verdict(times, times is not None and times >= 10),
            }
        )
        if name.startswith("slalom"):
            ie = _get(entry, "IESOVG", "query_s")
            ep = _get(entry, "extremitypathfinder", "query_s")
            times = ep / ie if ie and ep else None
            rows.append(
                {
                    "target": f"prepared map {name}: IESOVG per query ≥ {PER_QUERY_FACTOR:g}x faster than "
                    "extremitypathfinder",
                    "figure": factor(ep, ie),
                    "verdict": _verdict(times, times is not None and times >= PER_QUERY_FACTOR),
                }
            )
    return rows


def _margin_targets(margin: dict) -> list[dict[str, str]]:
    """Margin 5 m one-shot against margin 0, and the exact lengths against the lower bound, per field."""
    rows = []
    for name, entry in margin.items():
        zero, arcs = _get(entry, "0 m", "median_s"), _get(entry, "5 m arcs", "median_s")
        times = arcs / zero if arcs and zero else None
        rows.append(
            {
                "target": f"{name}: margin 5 m one-shot ≤ {MARGIN_FACTOR:g}x margin 0",
                "figure": factor(arcs, zero),
                "verdict": _verdict(times, times is not None and times <= MARGIN_FACTOR),
            }
        )
        length, low = entry.get("length"), entry.get("lower_bound")
        rows.append(
            {
                "target": f"{name}: margin 5 m length within [L, 1.001 L] of the lower bound L",
                "figure": "–" if not length or not low else f"{length / low:.6f} L",
                "verdict": _verdict(length, bool(entry.get("within"))),
            }
        )
    return rows


def _ns(points: Sequence[tuple[float, float | None]]) -> list[tuple[str, float | None]]:
    return [(f"{n:g}", t) for n, t in points if t]


def chart_series(figures: dict) -> dict[str, list[tuple[float, float]]]:
    """One-shot seconds against N: ours from Table 1, the peers from the race on the same fields."""
    series: dict[str, list[tuple[float, float]]] = {}
    for name in ("VG", "ESOVG", "IESOVG"):
        series[name] = [
            (float(n), t) for n in figures["paper"] if (t := _get(figures["paper"], n, name, "median_s"))
        ]
    for name in ("pyvisgraph", "extremitypathfinder"):
        series[name] = [
            (float(n), t)
            for n in figures["random_race"]
            if (t := _get(figures["random_race"], n, name, "oneshot_s"))
        ]
    return series


def _target_table(figures: dict) -> str:
    return table(
        ("target (planner issue)", "measured", "verdict"),
        [(t["target"], t["figure"], t["verdict"]) for t in figures["targets"]],
    )


def _headline_rows(figures: dict) -> list[tuple[str, ...]]:
    race = figures["random_race"]
    rows = []
    for n, entry in race.items():
        keys = ("VG", "IESOVG", "pyvisgraph", "extremitypathfinder", OURS_5M)
        cells = [_get(entry, k, "oneshot_s") for k in keys]
        vg, ie, pv, ep, ie5 = cells
        rows.append((n, *(ms(c) for c in cells), ratio(pv, vg), ratio(ep, ie), factor(ie5, ie)))
    return rows


def _hard_rows(figures: dict) -> list[tuple[str, ...]]:
    rows = []
    for name, entry in figures["hard_race"].items():
        keys = ("VG", "IESOVG", "pyvisgraph", "extremitypathfinder", OURS_5M)
        cells = [_get(entry, k, "oneshot_s") for k in keys]
        queries = [_get(entry, k, "query_s") for k in ("IESOVG", "extremitypathfinder")]
        detour = entry.get("detour")
        rows.append(
            (
                name,
                "–" if detour is None else f"{detour:.2f}x",
                *(ms(c) for c in cells),
                ratio(cells[3], cells[1]),
                factor(cells[4], cells[1]),
                ms(queries[0]),
                ms(queries[1]),
            )
        )
    return rows


def _improvement_line(figures: dict) -> str:
    """IESOVG's saving against our VG over the paper's range, beyond it and on the hard fields."""

    def saving(entry: dict, key: str) -> float | None:
        vg, ie = _get(entry, "VG", key), _get(entry, "IESOVG", key)
        return 100.0 * (vg - ie) / vg if vg and ie else None

    paper = {int(n): saving(e, "median_s") for n, e in figures["paper"].items()}
    easy = sorted(v for n, v in paper.items() if n <= 200 and v is not None)
    if not easy:
        return ""
    big = max(paper)
    hard = [v for e in figures["hard_race"].values() if (v := saving(e, "oneshot_s")) is not None]
    text = (
        f"IESOVG against our own VG on the paper's range (N = 15–200): median saving "
        f"{statistics.median(easy):.0f} % (from {easy[0]:.0f} % to {easy[-1]:.0f} %). The paper reports "
        "90–97 % against a VG that builds every visibility edge; ours is A* over a lazily built graph that "
        "tests visibility only for the bitangent candidates the search reaches, in key order, so on these "
        "near-straight fields the rhombus has little left to save."
    )
    if paper[big] is not None:
        text += f" At N = {big} IESOVG saves {paper[big]:.0f} %"
        text += f"; on the hard fields {min(hard):.0f}–{max(hard):.0f} %." if hard else "."
    return text


def _margin_title(figures: dict) -> str:
    return next((t for t in figures["markdown"] if t.startswith(MARGIN)), "")


def _completeness_line(figures: dict) -> str:
    c = figures["completeness"]
    if not c:
        return ""
    tally = c["tally"]
    fields = tally["vg"]["found"] + tally["vg"]["no path"]
    return (
        f"Completeness: on {fields} random fields with 50 obstacles, VG found {tally['vg']['found']} "
        f"paths and IESOVG {tally['iesovg']['found']}, {tally['iesovg']['feasible']} feasible (shapely), "
        f"{tally['iesovg']['exact']} equal to VG's length; ESOVG (rho = 14, no widening) refused "
        f"{tally['esovg']['no path']} unsafe pruned paths. extremitypathfinder agreed with VG on "
        f"{c['oracle_agree']} of {c['oracle_fields']} fields checked."
    )


def markdown(figures: dict) -> str:
    """The headline: machine, targets, one-shot figures on the paper's and the hard fields."""
    m = figures["machine"]
    numba = m.get("numba", "not installed")
    machine_line = (
        f"{m.get('cores (nproc)')} cores ({m.get('CPU')}), Python {m.get('Python')}, numpy {m.get('numpy')}, "
        f"shapely {m.get('shapely')}; peers pyvisgraph {m.get('pyvisgraph')} and extremitypathfinder "
        f"{m.get('extremitypathfinder')} (numba {numba}). Load average at start: "
        f"{m.get('load average at start (1/5/15 min)')}."
    )
    parts = [
        f"Figures from one run of the **{figures['profile']}** set on {figures['date_utc']} UTC, "
        f"{figures['elapsed_s']:.0f} s in all, on this 2-core machine "
        "(other work may share it; see the load average): "
        f"{machine_line}",
        _target_table(figures),
        f"One-shot (build the map + one query, median of {figures['runs']}, contenders alternating in one "
        "process) on the paper's random fields; ratios are measured in the same run:",
        table(
            (
                "N",
                "VG ms",
                "IESOVG ms",
                "pyvisgraph ms",
                "extremitypathfinder ms",
                f"{OURS_5M} ms",
                "pyvisgraph ÷ VG",
                "extremitypathfinder ÷ IESOVG",
                f"{OURS_5M} ÷ IESOVG",
            ),
            _headline_rows(figures),
        ),
        "Hard fields (slaloms: walls with alternating gaps plus clutter; dense clutter with random "
        "start/goal pairs), one-shot and per query on a prepared map:",
        table(
            (
                "field",
                "optimum ÷ straight",
                "VG ms",
                "IESOVG ms",
                "pyvisgraph ms",
                "extremitypathfinder ms",
                f"{OURS_5M} ms",
                "extremitypathfinder ÷ IESOVG",
                f"{OURS_5M} ÷ IESOVG",
                "IESOVG per query ms",
                "extremitypathfinder per query ms",
            ),
            _hard_rows(figures),
        ),
        "What the margin costs (IESOVG one-shot at 0 m against 5 m: polygonal corners, the planner before "
        "exact clearance, and exact arcs with `corner_error=0.05`), with the exact lengths against a "
        "lower bound L from shapely-buffered obstacles:",
        figures["markdown"].get(_margin_title(figures), ""),
        _improvement_line(figures),
        _completeness_line(figures),
    ]
    return "\n\n".join(p for p in parts if p)


README_INTRO = """\
Measured by `bench/` side by side with the Python peers [pyvisgraph](https://pypi.org/project/pyvisgraph/)
and [extremitypathfinder](https://pypi.org/project/extremitypathfinder/) (numba-compiled), on the same
seeded fields, in one process. `make bench` runs the whole set (under 15 minutes here) and writes
`bench/results/`; `make bench-quick` runs a smaller set in under 2 minutes (results in
`bench/results/tmp/quick/`, not committed). Path lengths are compared to 1e-6 and every leg is checked
with shapely. The peers know no margins, so everything races at margin 0, with our IESOVG at a 5 m
margin (exact clearance, `corner_error=0.05`) timed beside them as the margin column. A peer is
skipped at a size where one run is predicted to take over 2 minutes, or its 5 runs together over 300 s
(75 s on each hard field), which keeps `make bench` within its 15 minutes; the tables say so where that
happens. Our own methods are run once only where their 5 runs would take over a minute (marked "1 run").
""".strip()
README_LINKS = """\
Full tables: [the paper's tables](bench/results/paper.md) (Table 1: VG / ESOVG / IESOVG for N = 15 to
5000, the rho and step sweeps, completeness), [the peer race](bench/results/peers.md) (one-shot and per
query), [the machine](bench/results/machine.md).
""".strip()


def update_readme(readme: str, figures: dict) -> str:
    """README text with the Performance section rewritten from figures."""
    body = "\n\n".join(
        (
            README_INTRO,
            markdown(figures),
            README_LINKS,
            "![one-shot time against N, log-log](bench/results/chart.svg)",
        )
    )
    return replace_readme_section(readme, body)
