"""`python -m bench [--quick] [--update-readme]`: run the benchmark set and write bench/results/.

The full set (`make bench`) writes bench/results/; the quick set (`make bench-quick`, smaller sizes, for
development) writes bench/results/tmp/quick/, which git ignores, so it never overwrites the published
figures. `--update-readme` also rewrites the README's Performance section from the full results.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import planner
from bench import margin, paper, peers, summary
from bench.fields import Field, clutter_field, random_field, slalom_field
from bench.report import Section, chart_svg, machine, machine_table
from bench.timing import Growth

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "bench" / "results"

CHART_TITLE = "One-shot time vs N, paper fields (log-log; from N = 1000 at the density of N = 200)"
# our methods are repeated at a size only while their 5 runs fit in this (N = 5000 would not)
OURS_BUDGET_S = 60.0
PAPER_SIZES = (15, 30, 45, 60, 75, 90, 105, 120, 135, 150, 200, 500, 1000, 5000)


@dataclass(frozen=True, slots=True)
class Profile:
    """The sizes and repeat counts of one benchmark set."""

    name: str
    out: Path
    runs: int
    paper_sizes: Sequence[int]
    sweep_fields: Sequence[Field]
    completeness_fields: int
    oracle_fields: int
    peer_sizes: Sequence[int]
    hard_fields: Sequence[Field]
    margin_fields: Sequence[Field]
    # a peer is skipped on a field where all its runs together would pass this (random, hard fields)
    peer_budget_s: float
    hard_budget_s: float


def full(out: Path = RESULTS) -> Profile:
    """`make bench`: the paper's sizes and beyond; sized to finish in well under 15 minutes on 2 cores.

    A peer's 5 runs at N = 200 take about 1.5 minutes (pyvisgraph); a peer runs a paper field only where
    its 5 runs fit in 300 s and a hard field where they fit in 75 s, which keeps the whole set inside
    its budget.
    """
    return Profile(
        name="full",
        out=out,
        runs=5,
        paper_sizes=PAPER_SIZES,
        sweep_fields=(*map(random_field, (50, 100, 150, 200, 500)), slalom_field(8, 100)),
        completeness_fields=100,
        oracle_fields=20,
        peer_sizes=(15, 50, 100, 200, 500, 1000),
        hard_fields=(
            slalom_field(8, 100),
            slalom_field(12, 150, side_m=1500.0),
            clutter_field(150, pairs=10),
        ),
        margin_fields=(random_field(60), random_field(200), slalom_field(6, 60), slalom_field(8, 100)),
        peer_budget_s=300.0,
        hard_budget_s=75.0,
    )


def quick(out: Path = RESULTS / "tmp" / "quick") -> Profile:
    """`make bench-quick`: the same code on smaller sizes, for development (under 2 minutes)."""
    return Profile(
        name="quick",
        out=out,
        runs=5,
        paper_sizes=(*PAPER_SIZES[:11], 1000),
        sweep_fields=(random_field(200), slalom_field(4, 30)),
        completeness_fields=10,
        oracle_fields=3,
        peer_sizes=(15, 30, 50),
        hard_fields=(slalom_field(4, 30), clutter_field(40, pairs=5)),
        margin_fields=(random_field(60), slalom_field(4, 30)),
        peer_budget_s=15.0,
        hard_budget_s=15.0,
    )


def tiny(out: Path = RESULTS / "tmp" / "tiny") -> Profile:
    """A smoke set for the tests: every code path, tiny fields, single runs."""
    return Profile(
        name="tiny",
        out=out,
        runs=1,
        paper_sizes=(5, 10),
        sweep_fields=(random_field(10), slalom_field(2, 4)),
        completeness_fields=2,
        oracle_fields=1,
        peer_sizes=(5, 10),
        hard_fields=(slalom_field(2, 4), clutter_field(8, pairs=2)),
        margin_fields=(random_field(10), slalom_field(2, 4)),
        peer_budget_s=15.0,
        hard_budget_s=15.0,
    )


PROFILES = {"full": full, "quick": quick, "tiny": tiny}


def run(profile: Profile) -> list[Section]:
    """Every section of the set, printing each as it finishes."""
    facts = machine()
    sections = [Section("Machine", machine_table(facts), facts)]
    planner.warm_up()  # the compiled kernels load (or compile) before any call is timed
    ours_growth = Growth(runs=profile.runs, total_s=OURS_BUDGET_S)
    steps = (
        lambda: paper.main_table(profile.paper_sizes, runs=profile.runs, growth=ours_growth),
        lambda: paper.sweep(
            profile.sweep_fields, runs=profile.runs, growth=Growth(), parameter="rho", values=(10, 12, 14, 15)
        ),
        lambda: paper.sweep(
            profile.sweep_fields, runs=profile.runs, growth=Growth(), parameter="rho_step", values=(6, 8, 10)
        ),
        lambda: margin.margin_table(profile.margin_fields, runs=profile.runs),
        lambda: paper.completeness(profile.completeness_fields, 50, oracle_fields=profile.oracle_fields),
        lambda: peers.random_race(
            profile.peer_sizes,
            runs=profile.runs,
            growth=Growth(runs=profile.runs, total_s=profile.peer_budget_s),
        ),
        lambda: peers.hard_race(
            profile.hard_fields,
            runs=profile.runs,
            growth=Growth(runs=profile.runs, total_s=profile.hard_budget_s),
        ),
    )
    peers.warm_up(peers.contenders(), random_field(15))
    for step in steps:
        began = time.perf_counter()
        section = step()
        sections.append(section)
        print(
            f"## {section.title}  ({time.perf_counter() - began:.0f} s)\n\n{section.markdown}\n", flush=True
        )
    return sections


def write(profile: Profile, sections: list[Section], elapsed_s: float) -> None:
    profile.out.mkdir(parents=True, exist_ok=True)
    by_title = {s.title: s for s in sections}
    groups = {
        "machine.md": ["Machine"],
        "paper.md": [t for t in by_title if t.startswith(("Table", "Margin", "Completeness"))],
        "peers.md": [t for t in by_title if t.startswith("Peers")],
    }
    for name, titles in groups.items():
        text = "\n\n".join(f"## {t}\n\n{by_title[t].markdown}" for t in titles)
        (profile.out / name).write_text(f"# {summary.HEADINGS[name]}\n\n{summary.PROVENANCE}\n\n{text}\n")
    figures = summary.collect(sections, profile.name, profile.runs, elapsed_s)
    (profile.out / "summary.json").write_text(json.dumps(figures, indent=1) + "\n")
    (profile.out / "summary.md").write_text("# Benchmark summary\n\n" + summary.markdown(figures) + "\n")
    (profile.out / "chart.svg").write_text(chart_svg(summary.chart_series(figures), title=CHART_TITLE))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=sorted(PROFILES), default="full", help="which set to run (full)")
    parser.add_argument(
        "--quick", action="store_const", const="quick", dest="set", help="same as --set quick"
    )
    parser.add_argument("--out", type=Path, help="results directory (default: by set, see above)")
    parser.add_argument(
        "--update-readme",
        action="store_true",
        help="rewrite README.md's Performance section from bench/results/summary.json",
    )
    parser.add_argument("--readme-only", action="store_true", help="only --update-readme, run nothing")
    args = parser.parse_args(argv)
    if not args.readme_only:
        profile = PROFILES[args.set](args.out) if args.out else PROFILES[args.set]()
        began = time.perf_counter()
        sections = run(profile)
        elapsed = time.perf_counter() - began
        write(profile, sections, elapsed)
        print(f"{profile.name} benchmark set: {elapsed:.0f} s; results in {profile.out}")
    if args.update_readme or args.readme_only:
        figures = json.loads((RESULTS / "summary.json").read_text())
        readme = ROOT / "README.md"
        readme.write_text(summary.update_readme(readme.read_text(), figures))
        print("README.md Performance section updated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
