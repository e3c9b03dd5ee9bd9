"""examples/ at their tiny size, each in its own process: they run end to end and print a result."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("script, expect", [("sb3_ppo_rigid_sliding.py", "'success_rate'"),
                                            ("torchrl_ppo_hepi.py", "'iteration': 1")])
def test_example_runs_at_tiny_size(script, expect):
    run = subprocess.run([sys.executable, "-W", "ignore", str(EXAMPLES / script), "--tiny"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert expect in run.stdout, run.stdout[-2000:]
