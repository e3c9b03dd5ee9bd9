"""scripts/claims.py: the verdict rule, and the claims tables of the docs made from the committed reports."""

import importlib.util
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).parents[1] / "scripts" / "claims.py"


def _script():
    spec = importlib.util.spec_from_file_location("claims", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["claims"] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


claims = _script()
S = claims.Score


@pytest.mark.parametrize("a, b, relation, expected", [
    (S(0.9, 0.8, 1.0, 3), S(0.2, 0.0, 0.5, 3), "greater", "agree"),
    (S(0.2, 0.0, 0.5, 3), S(0.9, 0.8, 1.0, 3), "greater", "disagree"),
    (S(0.6, 0.3, 0.9, 3), S(0.4, 0.1, 0.7, 3), "greater", "not significant (the paper's direction)"),
    (S(0.3, 0.0, 0.7, 3), S(0.5, 0.0, 0.8, 3), "greater", "not significant (opposite direction)"),
    (S(0.5, 0.5, 0.5, 3), S(0.5, 0.5, 0.5, 3), "greater", "not significant (equal)"),
    (S(0.98, 0.94, 1.0, 3), S(0.97, 0.9, 1.0, 3), "similar", "agree"),
    (S(1.0, 1.0, 1.0, 3), S(0.05, 0.0, 0.14, 3), "similar", "disagree"),
    (S(0.27, 0.0, 0.66, 3), S(0.0, 0.0, 0.0, 3), "similar", "not significant"),  # CIs touch, IQMs apart
])
def test_a_pairs_verdict_follows_the_rule(a, b, relation, expected):
    assert claims.verdict(a, b, relation) == expected


def test_an_unknown_relation_and_a_missing_report_row_are_named():
    with pytest.raises(ValueError, match="relation: expected"):
        claims.verdict(S(1, 1, 1, 1), S(1, 1, 1, 1), "better")
    rows = [{"task": "rigid-sliding", "method": "hepi + trpl", "success": "1", "success_low": "1",
             "success_high": "1", "seeds": "3"}]
    assert claims.score(rows, "rigid-sliding", "hepi + trpl", "success", {}) == S(1.0, 1.0, 1.0, 3)
    with pytest.raises(ValueError, match="rope-closing / hepi \\+ trpl.*0 report rows"):
        claims.score(rows, "rope-closing", "hepi + trpl", "success", {})


def test_the_docs_hold_the_claims_tables_of_the_committed_reports():
    every = claims.load()
    assert all(("compare" in c) != ("status" in c) for c in every), "each claim: compare or status"
    root = SCRIPT.parents[1]
    assert claims.results_table(every) in (root / "docs" / "RESULTS.md").read_text(), \
        "RESULTS.md's claims table is stale: paste `python scripts/claims.py`"
    assert claims.readme_table(every) in (root / "README.md").read_text(), \
        "README's claims table is stale: paste `python scripts/claims.py --readme`"


def test_a_pair_can_compare_one_method_in_two_settings(monkeypatch):
    """a_where / b_where: robustness's claims compare HEPi with itself, low against high resolution."""
    def row(resolution, noise, success, low, high):
        return {"task": "rigid-pushing", "method": "hepi + trpl", "resolution": resolution,
                "noise pos (m)": noise, "success": success, "success_low": low, "success_high": high,
                "seeds": "3"}
    rows = [row("low", "0.0", "0.9", "0.8", "1.0"), row("high", "0.0", "0.85", "0.7", "0.95"),
            row("low", "0.05", "0.1", "0.0", "0.2")]
    monkeypatch.setattr(claims, "read_report", lambda report, table: rows)
    claim = {"report": "robustness-cpu", "table": "robustness", "compare": [
        {"task": "rigid-pushing", "where": {"noise pos (m)": 0.0}, "label": "no noise",
         "a": "hepi + trpl", "a_where": {"resolution": "low"},
         "b": "hepi + trpl", "b_where": {"resolution": "high"}, "relation": "similar"},
        {"task": "rigid-pushing", "where": {"resolution": "low"}, "label": "low resolution",
         "a": "hepi + trpl", "a_where": {"noise pos (m)": 0.0},
         "b": "hepi + trpl", "b_where": {"noise pos (m)": 0.05}, "relation": "greater"}]}
    m = claims.measure(claim)
    assert m.verdicts == [("HEPi, resolution low vs HEPi, resolution high", "agree"),
                          ("HEPi, noise pos 0.0 m vs HEPi, noise pos 0.05 m", "agree")]
    assert m.scores(2) == ("no noise: HEPi, resolution low 0.90 [0.80, 1.00], HEPi, resolution high "
                           "0.85 [0.70, 0.95]; low resolution: HEPi, noise pos 0.0 m 0.90 [0.80, 1.00], "
                           "HEPi, noise pos 0.05 m 0.10 [0.00, 0.20] (3 seeds)")


def test_method_names_say_the_algorithm_where_a_claim_compares_algorithms():
    assert claims.method_name("hepi + trpl") == "HEPi"
    assert claims.method_name("hepi + trpl", algos=True) == "HEPi + TRPL"
    assert claims.method_name("transformer + ppo") == "Transformer + PPO"
    assert claims.method_name("hepi + ppo, arm=ppo-0.1") == "HEPi + PPO clip 0.1"
    assert claims.method_name("hepi + ppo, arm=ppo-0.3-anneal") == "HEPi + PPO clip 0.3 annealed"


def test_a_claim_on_another_metric_names_it(monkeypatch):
    cells = [("hepi + trpl", "-0.7", "-0.8", "-0.6"), ("hepi + ppo", "-0.75", "-0.9", "-0.65")]
    rows = [{"task": "rigid-sliding", "method": m, "return": r, "return_low": lo, "return_high": hi,
             "seeds": "3"} for m, r, lo, hi in cells]
    monkeypatch.setattr(claims, "read_report", lambda report, table: rows)
    m = claims.measure({"report": "algo-cpu", "metric": "return", "compare": [
        {"task": "rigid-sliding", "a": "hepi + trpl", "b": "hepi + ppo", "relation": "similar"}]})
    assert m.verdicts == [("HEPi + TRPL vs HEPi + PPO", "agree")]
    assert m.scores(2) == ("rigid-sliding (return): HEPi + TRPL -0.70 [-0.80, -0.60], "
                           "HEPi + PPO -0.75 [-0.90, -0.65] (3 seeds)")
