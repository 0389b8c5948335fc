"""Several batter-search workers on one study through a real PostgreSQL server."""

import sys

import optuna
import pytest
from helpers import run_workers
from optuna.trial import TrialState
from postgres import binaries, server

from batter.strokes.table import DEFAULT_DIR
from stroke_search.loop import workers
from stroke_search.loop.config import SearchConfig

pytestmark = pytest.mark.skipif(
    binaries() is None, reason="needs Debian's postgresql (the README's test command installs it)"
)


@pytest.mark.slow
def test_three_workers_share_one_study_and_its_budget(tmp_path):
    with server() as url:
        # The server trusts loopback, so a password is ignored there; it must not be written.
        secret = url.replace("postgres@", "postgres:SECRET-PW@")
        args = [sys.executable, "-m", "stroke_search", "--target", "left", "--trials", "30"]
        args += ["--rollouts", "2", "--batch", "3", "--storage", secret, "--resume", "--quiet"]
        args += ["--warm-start", str(DEFAULT_DIR)]  # so that 30 trials surely find a stroke
        procs = run_workers(args, 3, tmp_path)
        study = optuna.load_study(
            study_name=SearchConfig("left", 0.6, 1, rollouts=2).study_name, storage=url
        )
        trials = study.trials
        # Exactly the budget, however the workers interleaved; nothing left running.
        assert workers.counted(study) == 30
        assert not [t for t in trials if t.state in workers.IN_FLIGHT]
        extra = [t for t in trials if t.state == TrialState.FAIL]
        assert all(t.user_attrs.get("reason") == "over budget" for t in extra)
        pids = {t.user_attrs[workers.WORKER]["pid"] for t in trials}
        assert pids == {p.pid for p in procs}  # all three did work
        assert sorted(t.number for t in trials) == list(range(len(trials)))
        written = [f for f in tmp_path.rglob("*") if f.is_file()]
        assert any(f.name == "config.json" for f in written)
        assert not [f for f in written if b"SECRET-PW" in f.read_bytes()]
