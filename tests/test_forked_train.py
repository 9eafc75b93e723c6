"""The tests' fork-server runner gives what ``subprocess.run(capture_output=True, text=True)`` of a fresh
interpreter gives: output, exit status, working directory, environment, argv, exit handlers, timeouts."""

import os
import subprocess
import textwrap

import pytest

from tests import forked_train

SCRIPT = """
import atexit, os, sys
atexit.register(lambda: print("exit handler ran"))
print("cwd", os.getcwd())
print("argv", sys.argv[1:])
print("variable", os.environ.get("FORKED_TRAIN_TEST"))
print("to stderr", file=sys.stderr)
{ending}
"""


def run(tmp_path, ending: str, timeout: float = 60) -> subprocess.CompletedProcess:
    script = tmp_path / "script.py"
    script.write_text(SCRIPT.format(ending=textwrap.dedent(ending)))
    env = dict(os.environ, FORKED_TRAIN_TEST="given")
    return forked_train.run(script, ["a=1", "b=two words"], tmp_path, env, timeout)


def test_output_cwd_environment_argv_and_exit_handlers_are_the_childs_own(tmp_path):
    result = run(tmp_path, "raise SystemExit(3)")
    assert result.returncode == 3
    assert result.stdout.splitlines() == [
        f"cwd {tmp_path}", "argv ['a=1', 'b=two words']", "variable given", "exit handler ran"
    ]
    assert result.stderr == "to stderr\n"
    assert "FORKED_TRAIN_TEST" not in os.environ


@pytest.mark.parametrize(
    ("ending", "code", "stderr_end"),
    [
        ("pass", 0, "to stderr\n"),
        ("raise SystemExit(None)", 0, "to stderr\n"),
        ("raise SystemExit('error: told in one line')", 1, "error: told in one line\n"),
        ("raise RuntimeError('boom')", 1, "RuntimeError: boom\n"),
        ("import os; os._exit(7)", 7, "to stderr\n"),
    ],
)
def test_exit_status_is_the_interpreters(tmp_path, ending, code, stderr_end):
    result = run(tmp_path, ending)
    assert result.returncode == code
    assert result.stderr.endswith(stderr_end)


def test_a_run_past_its_timeout_is_killed_and_raises(tmp_path):
    with pytest.raises(subprocess.TimeoutExpired):
        run(tmp_path, "open('pid', 'w').write(str(os.getpid())); import time; time.sleep(600)", timeout=2)
    with pytest.raises(ProcessLookupError):
        os.kill(int((tmp_path / "pid").read_text()), 0)
