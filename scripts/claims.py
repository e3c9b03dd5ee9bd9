"""The paper's claims against our measurements: the tables of docs/RESULTS.md and the README.

    python scripts/claims.py            # docs/RESULTS.md's table ("The paper's claims")
    python scripts/claims.py --readme   # the README's short one

Reads docs/claims.yaml (each claim, its experiment and the pairs of methods it compares) and the
committed `hepi report` tables it names (docs/media/experiments/<report>/final.csv or
generalization.csv: IQM over seeds and its 95% stratified-bootstrap CI per cell). A pair's verdict:

- relation "greater" (the paper: a above b): **agree** when a's CI lies above b's, **disagree**
  when below; otherwise **not significant**, with the direction of the point estimates;
- relation "similar": **agree** when each IQM lies inside the other's CI, **disagree** when the CIs
  are apart, otherwise **not significant**.
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass
from pathlib import Path

import yaml

ROOT = Path(__file__).parents[1]
CLAIMS = ROOT / "docs" / "claims.yaml"
REPORTS = ROOT / "docs" / "media" / "experiments"
NAMES = {"hepi": "HEPi", "empn": "EMPN", "transformer": "Transformer", "gnn": "GNN",
         "heterognn": "HeteroGNN", "trpl": "TRPL", "ppo": "PPO"}


@dataclass(frozen=True)
class Score:
    """One cell of a report: the IQM over seeds and its 95% CI."""

    iqm: float
    low: float
    high: float
    seeds: int

    def text(self, digits: int) -> str:
        return f"{self.iqm:.{digits}f} [{self.low:.{digits}f}, {self.high:.{digits}f}]"


def verdict(a: Score, b: Score, relation: str) -> str:
    """The verdict of one pair (the module's rule)."""
    if relation == "greater":
        if a.low > b.high:
            return "agree"
        if b.low > a.high:
            return "disagree"
        way = "the paper's direction" if a.iqm > b.iqm else "opposite direction" if a.iqm < b.iqm else "equal"
        return f"not significant ({way})"
    if relation == "similar":
        if a.low <= b.iqm <= a.high and b.low <= a.iqm <= b.high:
            return "agree"
        return "disagree" if a.low > b.high or b.low > a.high else "not significant"
    raise ValueError(f"relation: expected 'greater' or 'similar', got {relation!r}")


def method_name(method: str, algos: bool = False) -> str:
    """ "hepi + trpl" -> "HEPi" (TRPL is every claim's default; "HEPi + TRPL" with ``algos``, a claim
    about algorithms), "hepi + ppo" -> "HEPi + PPO", the `algo` experiment's "hepi + ppo,
    arm=ppo-0.1-anneal" -> "HEPi + PPO clip 0.1 annealed"."""
    model, _, algo = method.partition(" + ")
    algo, _, arm = algo.partition(", arm=")
    model, algo = NAMES.get(model, model), NAMES.get(algo, algo)
    if arm.startswith("ppo-"):
        algo += " clip " + arm.removeprefix("ppo-").replace("-anneal", " annealed")
    return model if algo == "TRPL" and not algos else f"{model} + {algo}"


def setting(where: dict) -> str:
    """A row selection as words: {"resolution": "low", "noise pos (m)": 0.05} -> ", resolution low,
    noise pos 0.05 m" (a column's unit after its value)."""
    words = []
    for key, value in where.items():
        name, _, unit = key.partition(" (")
        words.append(f", {name} {value}" + (f" {unit.removesuffix(')')}" if unit else ""))
    return "".join(words)


def read_report(report: str, table: str) -> list[dict]:
    path = REPORTS / report / f"{table}.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path.relative_to(ROOT)}: no such report table (hepi report ... --out "
                                f"docs/media/experiments/{report})")
    with path.open() as f:
        return list(csv.DictReader(f))


def score(rows: list[dict], task: str, method: str, metric: str, where: dict) -> Score:
    """The one report row of ``task`` / ``method`` (and ``where``'s columns)."""
    found = [r for r in rows if r["task"] == task and r["method"] == method
             and all(r[k] == str(v) for k, v in where.items())]
    if len(found) != 1:
        raise ValueError(f"{task} / {method} {where or ''}: {len(found)} report rows, expected 1")
    r = found[0]
    return Score(float(r[metric]), float(r[f"{metric}_low"]), float(r[f"{metric}_high"]), int(r["seeds"]))


@dataclass
class Measured:
    """A claim's scores per group (task and `where`) and its pairs' verdicts."""

    groups: dict[str, dict[str, Score]]
    verdicts: list[tuple[str, str]]  # (pair, verdict)

    def scores(self, digits: int) -> str:
        parts = [f"{group}: " + ", ".join(f"{side} {s.text(digits)}" for side, s in cell.items())
                 for group, cell in self.groups.items()]
        seeds = sorted({s.seeds for cell in self.groups.values() for s in cell.values()})
        return "; ".join(parts) + f" ({'/'.join(map(str, seeds))} seeds)"

    def verdict(self) -> str:
        found = list(dict.fromkeys(v for _, v in self.verdicts))
        if len(found) == 1:
            return found[0]
        return "; ".join(f"{pair}: {v}" for pair, v in self.verdicts)


def measure(claim: dict) -> Measured:
    rows = read_report(claim["report"], claim.get("table", "final"))
    metric = claim.get("metric", "success")
    groups: dict[str, dict[str, Score]] = {}
    verdicts = []
    algos = len({p[side].partition(" + ")[2] for p in claim["compare"] for side in "ab"}) > 1
    for pair in claim["compare"]:
        where = pair.get("where", {})
        group = pair.get("label") or pair["task"] + setting(where)
        if not metric.startswith("success"):  # the table's column says success: name any other
            group += f" ({metric})"
        cell = groups.setdefault(group, {})
        sides = []
        for side in ("a", "b"):  # a_where / b_where: one side's own rows (one method in two settings)
            own = pair.get(f"{side}_where", {})
            name = method_name(pair[side], algos) + setting(own)
            cell[name] = score(rows, pair["task"], pair[side], metric, {**where, **own})
            sides.append(name)
        name = " vs ".join(sides)
        if len({p["task"] for p in claim["compare"]}) > 1:  # pairs on several tasks: say which
            name = f"{group}: {name}"
        verdicts.append((name, verdict(cell[sides[0]], cell[sides[1]], pair["relation"])))
    return Measured(groups, verdicts)


def results_table(claims: list[dict]) -> str:
    lines = ["| the paper's claim (section 5) | experiment, command | ours: IQM success [95% CI] | verdict |",
             "|---|---|---|---|"]
    for c in claims:
        how = f"{c['experiment']}: `{c['command']}`"
        if "compare" in c:
            m = measure(c)
            ours, said = m.scores(3), m.verdict() + (f"; {c['note']}" if c.get("note") else "")
        else:
            ours, said = c["status"], "-"
        lines.append(f"| {c['claim']} | {how} | {ours} | {said} |")
    return "\n".join(lines)


def readme_table(claims: list[dict]) -> str:
    lines = ["| claim | ours | verdict |", "|---|---|---|"]
    for c in claims:
        if "compare" not in c:
            continue
        m = measure(c)
        said = m.verdict() + (f"; {c['short_note']}" if c.get("short_note") else "")
        lines.append(f"| {c['short']} | {m.scores(2)} | {said} |")
    return "\n".join(lines)


def load(path: Path = CLAIMS) -> list[dict]:
    return yaml.safe_load(path.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--readme", action="store_true", help="Print the README's table instead.")
    args = parser.parse_args()
    claims = load()
    print(readme_table(claims) if args.readme else results_table(claims))


if __name__ == "__main__":
    main()
