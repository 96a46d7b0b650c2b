"""The progress bar: shown on a terminal for a solve longer than about a second, silent with
--quiet and when stderr is not a terminal. The real command, on a real pseudo-terminal."""

from __future__ import annotations

import fcntl
import os
import pty
import select
import struct
import subprocess
import sys
import termios
from concurrent.futures import ThreadPoolExecutor

import pytest

from helpers import read_config


def slow_scene(scene_file):
    """The thesis' horizontal path cut into 600 segments with Newton shooting, the ball 0.2 higher
    (at the thesis' place this resolution ends link 2 inside it): about 2 s."""
    data = read_config("thesis_horizontal")
    data["path"].update(step=[-9.5 / 600, 0.0, 0.0], segments=600, dt=0.019 / 600)
    data["obstacles"][0]["center"] = [6.0, 5.7, 0.0]
    data["scheme"]["shooting"]["method"] = "newton"
    return scene_file(data, "slow.yaml")


def run(config, out, *, tty: bool, quiet: bool) -> tuple[int, str]:
    """Run `redundancy run` with stderr on a pseudo-terminal (or a pipe); returns (code, stderr)."""
    args = [sys.executable, "-m", "redundancy", "run", str(config), "--out", str(out)]
    if quiet:
        args.append("--quiet")
    if not tty:
        proc = subprocess.run(args, capture_output=True, text=True, timeout=120)
        return proc.returncode, proc.stderr
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # a real terminal's size
    try:
        proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=slave, stdin=subprocess.DEVNULL)
        os.close(slave)
        chunks = []
        while True:
            ready, _, _ = select.select([master], [], [], 0.2)
            if ready:
                try:
                    data = os.read(master, 65536)
                except OSError:  # the child closed the terminal
                    break
                if not data:
                    break
                chunks.append(data)
            elif proc.poll() is not None:
                break
        return proc.wait(timeout=120), b"".join(chunks).decode("utf-8", "replace")
    finally:
        os.close(master)


@pytest.mark.slow
def test_bar_on_a_terminal_only_and_not_when_quiet(tmp_path, scene_file):
    config = slow_scene(scene_file)
    cases = {"terminal": (True, False), "terminal --quiet": (True, True), "pipe": (False, False)}
    with ThreadPoolExecutor(len(cases)) as pool:
        futures = {
            name: pool.submit(run, config, tmp_path / name.replace(" ", "_"), tty=tty, quiet=quiet)
            for name, (tty, quiet) in cases.items()
        }
        outcomes = {name: f.result() for name, f in futures.items()}
    for name, (code, _) in outcomes.items():
        assert code == 0, (name, outcomes[name][1][-2000:])
    shown = outcomes["terminal"][1]
    assert "thesis_horizontal global-costate" in shown and "|lambda(t1)|=" in shown, shown[-2000:]
    assert "\r" in shown  # redrawn in place
    assert outcomes["terminal --quiet"][1] == ""
    assert outcomes["pipe"][1] == ""


@pytest.mark.slow
def test_a_quick_solve_shows_no_bar_even_on_a_terminal(tmp_path):
    code, err = run("thesis_vertical", tmp_path / "out", tty=True, quiet=False)
    assert code == 0 and "lambda(t1)" not in err and err.strip() == ""


def test_the_bar_names_the_figure_it_shows():
    """A shooting's bar shows |lambda(t1)|; direct renames it (its number is the gradient)."""
    import io

    from redundancy.cli.progress import ProgressBar

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    bar = ProgressBar("scene direct", stream=Terminal())
    bar(1, 0.5)
    assert bar.bar.postfix == "|lambda(t1)|=5.00e-01"
    bar.name_figure("max|dJ/dz|")
    bar(2, 0.25)
    assert bar.bar.postfix == "max|dJ/dz|=2.50e-01"
    bar.close()
