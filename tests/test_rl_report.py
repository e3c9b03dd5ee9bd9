"""``hepi report`` over synthetic run directories (config.yaml + log.jsonl as the trainer writes,
eval-*.json as hepi eval writes): tables, figures and index; which evaluation each number comes
from; refusals of empty and mixed inputs; the IQM and CI code against rliable and by hand."""

import contextlib
import io
import json
import os

import numpy as np
import pytest
from omegaconf import OmegaConf
from scipy import stats

from hepi.eval import report
from hepi.eval.evaluate import eval_name
from hepi.eval.stats import iqm, stratified_bootstrap_ci
from hepi.rl.logger import Logger


def _fake_run(root, task, model, seed, finals, options=None, experiment=None):
    run = root / f"{task}-{model}-trpl-{seed}-{len(list(root.iterdir()))}"
    run.mkdir()
    cfg = {"task": {"id": task, "options": options or {}}, "model": {"name": model, "options": {}},
           "algo": {"name": "trpl"}, "seed": seed}
    if experiment:
        cfg["experiment"] = experiment
    OmegaConf.save(OmegaConf.create(cfg), run / "config.yaml")
    log = Logger(run, tensorboard=False)
    for i, (ret, succ) in enumerate(finals):
        log.log(1000 * (i + 1), {"eval/return_mean": ret, "eval/success_rate": succ, "eval/num_episodes": 50})
    log.close()
    return run


def _fake_eval(run, changes, ret, succ=0.5):
    result = {"return_mean": ret, "success_rate": succ, "num_episodes": 100, "changes": changes,
              "checkpoint": str(run / "best.pt"), "name": eval_name(changes)}
    (run / eval_name(changes)).write_text(json.dumps(result))


def test_report_tables_figures_and_index(tmp_path):
    rng = np.random.default_rng(0)
    finals = {}
    runs = tmp_path / "sweep"
    runs.mkdir()
    for model in ("hepi", "transformer"):
        for seed in range(5):
            last = float(rng.normal(-2 if model == "hepi" else -4))
            finals.setdefault(model, []).append(last)
            _fake_run(runs, "rigid-sliding", model, seed, [(-7.0, 0.0), (last, 0.5)])
    out = tmp_path / "report"
    assert report.main([str(runs), "--out", str(out), "--reps", "300"]) == 0  # a sweep directory
    summary = json.loads((out / "summary.json").read_text())
    (cell,) = [c for c in summary["cells"] if c["method"] == "hepi + trpl"]
    est, low, high = cell["return"]
    assert est == np.float64(stats.trim_mean(finals["hepi"], 0.25)).item() and low <= est <= high
    assert cell["source"] == "last training evaluation in log.jsonl (final policy, 50 scenes)"
    (overall,) = [o for o in summary["overall"] if o["method"] == "transformer + trpl"]
    assert overall["seeds_per_task"] == 5 and overall["left_out"] == {}
    assert (out / "curves-rigid-sliding-return.png").stat().st_size > 1000
    assert (out / "final-return.png").is_file() and (out / "final-success.pdf").is_file()
    table = (out / "final.md").read_text()
    assert "| rigid-sliding | hepi + trpl | 5 |" in table and "last training evaluation in log.jsonl" in table
    rows = (out / "final.csv").read_text().splitlines()
    assert rows[0] == ("task,method,seeds,unfinished,frames,return,return_low,return_high,success,"
                       "success_low,success_high,from")
    index = (out / "index.md").read_text()
    assert "(final.md)" in index and "(final.csv)" in index and "![final-return](final-return.png)" in index
    assert "Final scores from: last training evaluation in log.jsonl" in index
    assert "have not finished" not in index and cell["frames"] == 2000 and cell["unfinished"] == 0


def test_a_run_still_training_is_counted_and_named(tmp_path):
    """A run whose log stops before total_frames, with max_minutes unspent, is unfinished."""
    for seed, total in enumerate((2000, 2000, 8000)):  # the third has trained 2000 of 8000 frames
        run = _fake_run(tmp_path, "rigid-sliding", "hepi", seed, [(-5.0, 0.0), (-3.0, 0.5)])
        cfg = OmegaConf.load(run / "config.yaml")
        cfg.total_frames, cfg.max_minutes = total, 60
        OmegaConf.save(cfg, run / "config.yaml")
    out = tmp_path / "report"
    assert report.main([str(tmp_path), "--out", str(out), "--reps", "100"]) == 0
    (cell,) = json.loads((out / "summary.json").read_text())["cells"]
    assert (cell["seeds"], cell["unfinished"], cell["frames"]) == (3, 1, 2000)
    assert "| rigid-sliding | hepi + trpl | 3 | 1 | 2000 |" in (out / "final.md").read_text()
    index = (out / "index.md").read_text()
    assert "**1 run has not finished training**" in index and ": 2000 of 8000 frames" in index
    runs = sorted(p for p in tmp_path.iterdir() if p.name.startswith("rigid"))
    assert report.main([*map(str, runs), str(runs[0]), "--out", str(out), "--reps", "100"]) == 0
    index = (out / "index.md").read_text()
    assert f"3 runs from 4 paths under {tmp_path.resolve().name}." in index and str(tmp_path) not in index


@pytest.mark.parametrize("task", ["rigid-sliding", "rope-closing"])  # with and without `resolution`
def test_final_scores_from_eval_json_say_so(tmp_path, task):
    for seed in range(3):
        _fake_eval(_fake_run(tmp_path, task, "hepi", seed, [(-5.0, 0.0)]), {}, -1.0 - seed)
    out = tmp_path / "report"
    assert report.main([str(tmp_path), "--out", str(out), "--reps", "100"]) == 0
    (cell,) = json.loads((out / "summary.json").read_text())["cells"]
    assert cell["return"][0] == -2.0 and cell["source"] == "eval.json (best.pt, 100 scenes)"
    assert not (out / "robustness.md").exists()  # eval.json alone: no noise, no other resolution
    assert report.main([str(tmp_path), "--out", str(out), "--reps", "100", "--final", "log"]) == 0
    (cell,) = json.loads((out / "summary.json").read_text())["cells"]
    assert cell["return"][0] == -5.0 and cell["source"].startswith("last training evaluation")


def test_report_refuses_empty_and_unevaluated_directories(tmp_path, capsys):
    assert report.main([str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "no run directory" in err and err.count("\n") == 1
    (_fake_run(tmp_path, "rigid-sliding", "hepi", 0, []) / "log.jsonl").touch()  # trained, never evaluated
    assert report.main([str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    assert "no run with an evaluation" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("a, b, says", [
    ({"shapes": ["plus"]}, {"shapes": ["plus", "star"]}, "shapes=['plus'] in"),
    ({}, {"features": "assisted"}, "features='paper' in"),
])
def test_report_refuses_a_cell_of_different_tasks(a, b, says, tmp_path, capsys):
    _fake_run(tmp_path, "rigid-sliding", "hepi", 0, [(-1.0, 0.0)], options=a)
    _fake_run(tmp_path, "rigid-sliding", "hepi", 1, [(-1.0, 0.0)], options=b)
    assert report.main([str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "mixes runs of different task options" in err and says in err and err.count("\n") == 1


def test_report_refuses_a_cell_of_different_final_evaluations(tmp_path, capsys):
    _fake_eval(_fake_run(tmp_path, "rigid-sliding", "hepi", 0, [(-1.0, 0.0)]), {}, -1.0)
    _fake_run(tmp_path, "rigid-sliding", "hepi", 1, [(-1.0, 0.0)])
    assert report.main([str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "mixes final evaluations: eval.json" in err and err.count("\n") == 1


def test_report_counts_a_seed_run_twice_once_by_its_latest_run(tmp_path, capsys):
    runs = tmp_path / "runs"
    runs.mkdir()
    old, new = (_fake_run(runs, "rigid-sliding", "hepi", 0, [(ret, 0.0)]) for ret in (-5.0, -1.0))
    os.utime(old / "log.jsonl", (1e9, 1e9))  # the first run's log is the older one, whatever the names
    _fake_run(runs, "rigid-sliding", "hepi", 1, [(-3.0, 0.0)])
    assert report.main([str(runs), "--out", str(tmp_path / "r")]) == 0
    note = (f"rigid-sliding / hepi + trpl: seed 0 was run 2 times; kept the latest, {new.name}; "
            f"left out {old.name}")
    assert f"hepi report: {note}" in capsys.readouterr().out.splitlines()
    assert f"- {note}" in (tmp_path / "r" / "index.md").read_text()
    (cell,) = json.loads((tmp_path / "r" / "summary.json").read_text())["cells"]
    assert cell["seeds"] == 2 and cell["return"][0] == pytest.approx(-2.0)  # IQM of -1 and -3


def test_report_refuses_a_seed_run_twice_with_other_settings(tmp_path, capsys):
    _fake_run(tmp_path, "rigid-sliding", "hepi", 0, [(-1.0, 0.0)])
    _fake_run(tmp_path, "rigid-sliding", "hepi", 0, [(-1.0, 0.0)], options={"features": "assisted"})
    assert report.main([str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "mixes runs of different task options: features=" in err and err.count("\n") == 1


def test_generalization_table_and_robustness_heat_map(tmp_path):
    gen = {"name": "generalization", "cell": ["task.options.shapes"]}
    unseen = {}
    for shapes in (["plus"], ["plus", "star"]):  # two cells, by the experiment's cell key
        for seed in range(3):
            run = _fake_run(tmp_path, "rigid-sliding", "hepi", seed, [(-3.0, 0.2)], {"shapes": shapes}, gen)
            _fake_eval(run, {}, -2.0)
            rest = [s for s in ("heart", "star", "triangle") if s not in shapes]
            unseen.setdefault(len(shapes), []).append(-4.0 - seed)
            _fake_eval(run, {"shapes": rest}, unseen[len(shapes)][-1], succ=0.1 * seed)
    for seed in range(2):
        run = _fake_run(tmp_path, "rigid-pushing", "hepi", seed, [(-3.0, 0.2)],
                        experiment={"name": "robustness"})
        for res in ("low", "high"):
            for pos in (0.0, 0.01):
                changes = {**({"resolution": res} if res == "high" else {}),
                           **({"noise-pos": pos} if pos else {})}
                _fake_eval(run, changes, -1.0 - pos * 100 - (res == "high") - seed)
    out = tmp_path / "report"
    assert report.main([str(tmp_path), "--out", str(out), "--reps", "100"]) == 0
    table = (out / "generalization.md").read_text()
    assert "| rigid-sliding | hepi + trpl | [plus,star] | 3 |" in table
    assert "eval-shapes=<unseen>.json (100 scenes)" in table
    row = next(r for r in (out / "generalization.csv").read_text().splitlines() if "[plus]" in r)
    assert f",{float(stats.trim_mean(unseen[1], 0.25))!r}," in row.replace("[plus]", "")
    assert (out / "generalization-success.png").is_file()
    rob = (out / "robustness.md").read_text()
    assert "| rigid-pushing | hepi + trpl | high | 0.01 | 0.0 | 2 | -3.500 [" in rob
    assert (out / "robustness-rigid-pushing-hepi-trpl.png").stat().st_size > 5000
    assert "(robustness.md)" in (out / "index.md").read_text()


def test_the_overall_score_names_the_runs_it_leaves_out(tmp_path):
    """The stratified bootstrap pairs as many runs per task as the task with the fewest has."""
    for task, seeds in (("rigid-sliding", 3), ("rope-closing", 2)):
        for seed in range(seeds):
            _fake_run(tmp_path, task, "hepi", seed, [(-3.0, 0.2)])
    out = tmp_path / "report"
    assert report.main([str(tmp_path), "--out", str(out), "--reps", "100"]) == 0
    (overall,) = json.loads((out / "summary.json").read_text())["overall"]
    assert overall["seeds_per_task"] == 2 and overall["left_out"] == {"rigid-sliding": 1}
    index = (out / "index.md").read_text()
    assert "Overall score of hepi + trpl: 2 runs per task" in index
    assert "runs left out of it: rigid-sliding 1" in index


def test_generalization_of_a_sweep_in_progress_leaves_its_training_runs_out(tmp_path, capsys):
    """A run still training has no after-training evaluations yet: with ``--final log`` the report
    covers the finished runs' unseen shapes; a finished run without them is an error."""
    gen = {"name": "generalization", "cell": ["task.options.shapes"]}
    runs = [_fake_run(tmp_path, "rigid-sliding", "hepi", seed, [(-3.0, 0.2)], {"shapes": ["plus"]}, gen)
            for seed in range(3)]
    for run in runs[:2]:
        _fake_eval(run, {"shapes": ["star"]}, -4.0)
    cfg = OmegaConf.load(runs[2] / "config.yaml")
    cfg.total_frames, cfg.max_minutes = 8000, 60  # 1000 of 8000 frames: still training
    OmegaConf.save(cfg, runs[2] / "config.yaml")
    out = tmp_path / "report"
    assert report.main([str(tmp_path), "--out", str(out), "--reps", "100", "--final", "log"]) == 0
    assert "| rigid-sliding | hepi + trpl | [plus] | 2 |" in (out / "generalization.md").read_text()
    cfg.total_frames = 1000  # now it has finished, and was never evaluated on unseen shapes
    OmegaConf.save(cfg, runs[2] / "config.yaml")
    assert report.main([str(tmp_path), "--out", str(out), "--reps", "100", "--final", "log"]) == 2
    assert "1 of 3 finished runs have no evaluation on unseen shapes" in capsys.readouterr().err


def test_curves_pair_the_evaluations_every_seed_made():
    """A seed cut off by its budget evaluates last at frames of its own: the curve keeps the frame
    counts all seeds share, each seed's value at them (not the n-th evaluation of each)."""
    def run(frames, values):
        curve = np.array([frames, values, np.array(frames) / 1000], dtype=float).T
        return {"curve": {"return": curve}}

    runs = [run([1000, 2000, 3000, 3400], [1, 2, 3, 4]), run([1000, 2000, 2600], [5, 6, 7]),
            run([1000, 2000, 3000], [8, 9, 10])]
    frames, minutes, values = report.shared_points(runs, "return")
    assert frames.tolist() == [1000, 2000] and values.tolist() == [[1, 2], [5, 6], [8, 9]]
    assert minutes.tolist() == [[1, 2], [1, 2], [1, 2]]


def test_iqm_and_ci_by_hand():
    assert iqm(np.arange(1.0, 9.0)) == 4.5  # 8 scores: the middle four, 3..6
    assert iqm(np.arange(10.0)) == np.mean(np.arange(2.0, 8.0))  # 10 scores: cut int(2.5) = 2 each side
    assert stratified_bootstrap_ci(np.full((5, 2), 3.0), reps=50) == (3.0, 3.0, 3.0)
    # two runs, one task: replicates are {a,a}, {a,b}, {b,a}, {b,b}; IQM of 2 scores is their mean
    est, low, high = stratified_bootstrap_ci(np.array([0.0, 1.0]), reps=4000)
    assert est == 0.5 and (low, high) == (0.0, 1.0)


def test_iqm_and_ci_match_rliable():
    # rliable imports absl, whose log handler keeps the stderr it sees and closes it when logging is
    # reconfigured (Hydra does): let it see a stream of its own, not pytest's capture
    with contextlib.redirect_stderr(io.StringIO()):
        rliable = pytest.importorskip("rliable.library")
        metrics = pytest.importorskip("rliable.metrics")
    scores = np.random.default_rng(3).normal(size=(10, 3)) * np.array([1.0, 2.0, 0.5])  # [runs, tasks]
    est, low, high = stratified_bootstrap_ci(scores, reps=20000)
    points, intervals = rliable.get_interval_estimates(
        {"m": scores}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=20000)
    assert est == pytest.approx(points["m"][0], abs=1e-12)
    width = high - low
    assert low == pytest.approx(intervals["m"][0, 0], abs=0.05 * width)
    assert high == pytest.approx(intervals["m"][1, 0], abs=0.05 * width)


@pytest.mark.parametrize("values", [[-14.041, -14.046, -14.043], [-3.0, -1.0], [0.25], [1200.0, 1210.5]])
def test_heat_map_colour_ticks_differ(values):
    low, high, fmt = report.colour_range(np.array(values))
    assert low <= min(values) and high >= max(values) and high > low
    ticks = np.linspace(low, high, 5)
    assert len({fmt % t for t in ticks}) == 5  # five colorbar ticks, five labels


def test_log_curves_draw_a_training_quantity_per_method(tmp_path, monkeypatch, capsys):
    """--log-curves KEY: a curve of a log.jsonl quantity per method, the IQM over seeds at the
    frames every seed logged it; a key no run logged is named with the keys there are."""
    runs = tmp_path / "sweep"
    runs.mkdir()
    entropy = {"hepi": [[1.0, 2.0], [3.0, 4.0], [5.0, 9.0]], "transformer": [[0.5, 0.5]]}
    for model, per_seed in entropy.items():
        for seed, values in enumerate(per_seed):
            run = _fake_run(runs, "rigid-sliding", model, seed, [(-3.0, 0.2)])
            log = Logger(run, tensorboard=False)  # appends to the run's log.jsonl
            for i, v in enumerate(values):
                log.log(500 * (i + 1), {"loss/entropy": v})
            log.close()
    drawn, save = {}, report._save

    def keep_lines(fig, path):
        drawn[path.name] = [(line.get_label(), line.get_ydata().tolist())
                            for ax in fig.axes for line in ax.lines]
        return save(fig, path)

    monkeypatch.setattr(report, "_save", keep_lines)
    out = tmp_path / "report"
    assert report.main([str(runs), "--out", str(out), "--reps", "10", "--final", "log",
                        "--log-curves", "loss/entropy"]) == 0
    assert (out / "curves-rigid-sliding-loss-entropy.png").is_file()
    lines = dict(drawn["curves-rigid-sliding-loss-entropy"])
    # three seeds: the IQM of 3 scores is their mean (the 25% cut rounds down to none per side)
    assert lines["hepi + trpl (3 seeds)"] == pytest.approx([3.0, 5.0])
    assert lines["transformer + trpl (1 seeds)"] == pytest.approx([0.5, 0.5])
    capsys.readouterr()
    assert report.main([str(runs), "--out", str(out), "--reps", "10", "--log-curves", "loss/kl"]) == 2
    err = capsys.readouterr().err
    assert "--log-curves loss/kl: no run's log.jsonl has it" in err and "loss/entropy" in err


def test_log_curves_alternatives_take_each_runs_own_key(tmp_path, monkeypatch):
    """--log-curves 'A|B': one figure of a quantity that algorithms log under different keys, each
    run drawn from the first of them it logged (PPO's approx_kl beside TRPL's projected KL)."""
    runs = tmp_path / "sweep"
    runs.mkdir()
    for model, key, values in [("hepi", "loss/approx_kl", [0.01, 0.03]),
                               ("transformer", "loss/kl_projected", [0.02, 0.02])]:
        run = _fake_run(runs, "rigid-sliding", model, 0, [(-3.0, 0.2)])
        log = Logger(run, tensorboard=False)
        for i, v in enumerate(values):
            log.log(500 * (i + 1), {key: v, "loss/entropy": 1.0})
        log.close()
    drawn, save = {}, report._save

    def keep_lines(fig, path):
        lines = [(line.get_label(), line.get_ydata().tolist()) for line in fig.axes[0].lines]
        drawn[path.name] = lines, fig.axes[0].get_ylabel()
        return save(fig, path)

    monkeypatch.setattr(report, "_save", keep_lines)
    out = tmp_path / "report"
    spec = "loss/approx_kl|loss/kl_projected"
    assert report.main([str(runs), "--out", str(out), "--reps", "10", "--final", "log",
                        "--log-curves", spec]) == 0
    lines, ylabel = drawn["curves-rigid-sliding-loss-approx_kl-or-loss-kl_projected"]
    assert dict(lines) == {"hepi + trpl (1 seeds)": pytest.approx([0.01, 0.03]),
                           "transformer + trpl (1 seeds)": pytest.approx([0.02, 0.02])}
    assert ylabel == "loss/approx_kl or loss/kl_projected\n(IQM, 95% CI)"  # too long for one line


def test_a_curve_of_one_evaluation_is_drawn_as_a_point(tmp_path, monkeypatch):
    run = _fake_run(tmp_path, "rigid-sliding", "hepi", 0, [(-3.0, 0.2)])  # one evaluation
    markers, save = [], report._save
    monkeypatch.setattr(report, "_save", lambda fig, path: markers.append(
        [line.get_marker() for ax in fig.axes for line in ax.lines]) or save(fig, path))
    report.plot_curves(report.cells_of([report.load_run(run)]), tmp_path, reps=10)
    assert markers and all(m == ["o"] for m in markers)


def test_frames_ticks_are_short():
    assert [report.frames_tick(v) for v in (0, 500, 16000, 250000, 1.5e6, 2e7)] == \
        ["0", "500", "16k", "250k", "1.5M", "20M"]
