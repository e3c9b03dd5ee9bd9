"""The `hepi` command: dispatch, help, and clear errors for unknown commands and benchmarks."""

from hepi import bench, cli


def test_help_lists_every_command(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in cli.COMMANDS:
        assert name in out


def test_unknown_command_names_the_choices(capsys):
    assert cli.main(["trian"]) == 2
    err = capsys.readouterr().err
    assert "unknown command 'trian'" in err and "train" in err


def test_bench_lists_and_rejects(capsys):
    assert cli.main(["bench", "--help"]) == 0
    assert "networks" in capsys.readouterr().out
    assert cli.main(["bench", "nope"]) == 2
    assert "unknown benchmark 'nope'" in capsys.readouterr().err


def test_every_benchmark_script_exists():
    for script, _ in bench.BENCHMARKS.values():
        assert (bench.BENCHMARKS_DIR / script).is_file(), script
