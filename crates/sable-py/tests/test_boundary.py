"""The Python boundary (issue 31): inputs that killed the interpreter raise instead."""

import subprocess
import sys
import textwrap

import pytest

import sable
from conftest import column


def test_a_dict_or_list_that_contains_itself_is_refused():
    d = column()
    d["simulation"]["self"] = d
    with pytest.raises(sable.ScenarioError, match="nested more than 32 deep"):
        sable.Simulation.dict_to_toml(d)
    d = column()
    loop = [1.0]
    loop.append(loop)
    d["fields"]["gravity"] = loop
    with pytest.raises(sable.ScenarioError, match="fields.gravity"):
        sable.Simulation.from_dict(d)
    deep = [0.0]
    for _ in range(100_000):
        deep = [deep]
    d = column()
    d["fields"]["gravity"] = deep
    with pytest.raises(sable.ScenarioError, match="nested more than 32 deep"):
        sable.Simulation.from_dict(d)
    # An ordinary scenario is within the limit.
    assert "[simulation]" in sable.Simulation.dict_to_toml(column())


def test_a_daemon_thread_reading_the_summary_at_shutdown_does_not_abort():
    script = textwrap.dedent(
        """
        import threading, sable, sys
        sys.path.insert(0, %r)
        from conftest import column
        sim = sable.Simulation.from_dict(column(count=20))
        def read():
            while True:
                sim.summary()
        threading.Thread(target=read, daemon=True).start()
        for _ in range(2000):
            sim.summary()
        """
        % (str(__import__("pathlib").Path(__file__).parent),)
    )
    for _ in range(5):
        done = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=120)
        assert done.returncode == 0, done.stderr.decode()
