"""Shared fixtures of the colour conformance suite.

* ``candela_bin``: builds ``target/release/candela`` once per session
  (``cargo build --release -q -p candela-cli --bin candela``) and returns its path. Set ``CANDELA_BIN`` to
  test a prebuilt binary instead (no build is run then).
* ``batch``: a function sending a list of request dicts to
  ``candela color batch`` in ONE subprocess call and returning the list of
  answers (each ``{"ok": ...}`` or ``{"error": "..."}``), one per request.
* ``ok``: like ``batch`` but asserts every answer is ``{"ok": ...}`` and returns
  the bare results.
* ``record``: ``record(name, max_rel, max_abs, tol_used, n, rtol, atol)`` notes the
  worst agreement of one comparison; the table is printed at the end of the run
  ("colour conformance: observed agreement") so the margins stay visible.

colour-science is imported with its warnings silenced (it warns about missing
matplotlib at import and about domains/shape alignment at run time); the
suite sets every alignment up explicitly, so those warnings carry no
information here.
"""

from __future__ import annotations

import json
import os
import subprocess
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# Silence colour-science before anything imports it.
warnings.filterwarnings("ignore", message=".*Matplotlib.*")
warnings.filterwarnings("ignore", module="colour")
import colour  # noqa: E402

colour.utilities.filter_warnings(
    colour_runtime_warnings=True, colour_usage_warnings=True, colour_warnings=True
)


def pytest_configure(config):
    # Same filters inside pytest's own warning capture.
    for line in (
        "ignore::colour.utilities.ColourWarning",
        "ignore:.*Matplotlib.*",
    ):
        config.addinivalue_line("filterwarnings", line)


@pytest.fixture(scope="session")
def candela_bin() -> Path:
    """Path of the release binary, built once per test session."""
    env_bin = os.environ.get("CANDELA_BIN")
    if env_bin:
        path = Path(env_bin)
        assert path.is_file(), f"CANDELA_BIN={env_bin} does not exist"
        return path
    proc = subprocess.run(
        # Only the package that provides the binary: a half-edited unrelated crate of
        # the workspace must not stop the colour suite (./test.sh builds everything).
        ["cargo", "build", "--release", "-q", "-p", "candela-cli", "--bin", "candela"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        pytest.exit(f"cargo build --release failed:\n{proc.stderr}", returncode=2)
    path = ROOT / "target" / "release" / "candela"
    assert path.is_file(), f"{path} missing after cargo build"
    return path


@pytest.fixture(scope="session")
def radiance_bin() -> Path:
    """The Radiance 6 binaries shipped in the pyradiance wheel."""
    try:
        import pyradiance
    except ImportError:
        pytest.skip("pyradiance is not installed (conformance/requirements.txt)")
    d = Path(pyradiance.__file__).parent / "bin"
    for tool in ("pvalue", "ra_tiff", "ra_xyze", "pfilt", "getinfo"):
        if not (d / tool).exists():
            pytest.skip(f"no Radiance {tool} in {d}")
    return d


def example_binary(name: str) -> Path:
    """Path of a candela-image example driver: from CANDELA_EXAMPLES (set by ./test.sh,
    which builds them all), else built here."""
    env_dir = os.environ.get("CANDELA_EXAMPLES")
    if env_dir:
        return Path(env_dir) / name
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "candela-image", "--example", name],
                   cwd=ROOT, check=True)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    return target / "release" / "examples" / name


def _send(bin_path: Path, requests: list[dict], timeout: float = 120.0) -> list[dict]:
    lines = "".join(json.dumps(r, allow_nan=True) + "\n" for r in requests)
    proc = subprocess.run(
        [str(bin_path), "color", "batch"],
        input=lines,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert "panicked" not in proc.stderr, f"candela panicked:\n{proc.stderr}"
    assert proc.returncode == 0, f"candela color batch exited {proc.returncode}:\n{proc.stderr}"
    answers = [json.loads(line) for line in proc.stdout.splitlines() if line.strip()]
    assert len(answers) == len(requests), (
        f"{len(requests)} requests but {len(answers)} answers; stderr:\n{proc.stderr}"
    )
    for a in answers:
        assert isinstance(a, dict) and len(a) == 1 and ("ok" in a or "error" in a), a
    return answers


@pytest.fixture(scope="session")
def batch(candela_bin):
    """``batch(requests) -> answers``: one subprocess call for the whole list."""

    def run(requests: list[dict]) -> list[dict]:
        return _send(candela_bin, requests)

    return run


@pytest.fixture(scope="session")
def ok(batch):
    """``ok(requests) -> results``: like ``batch`` but every answer must be ok."""

    def run(requests: list[dict]) -> list:
        answers = batch(requests)
        bad = [(r, a) for r, a in zip(requests, answers) if "ok" not in a]
        assert not bad, f"{len(bad)} requests failed, first: {str(bad[0])[:600]}"
        return [a["ok"] for a in answers]

    return run


_RECORDS: dict[str, tuple] = {}


@pytest.fixture(scope="session")
def record():
    def note(name, max_rel, max_abs, tol_used, n, rtol, atol):
        old = _RECORDS.get(name)
        if old is None or tol_used > old[2]:
            _RECORDS[name] = (max_rel, max_abs, tol_used, n, rtol, atol)

    return note


def pytest_terminal_summary(terminalreporter):
    import sys

    for name, mod in list(sys.modules.items()):
        if name.endswith("test_tonemap") and getattr(mod, "RESULTS", None):
            terminalreporter.section("tone mapping: 8-bit difference from Radiance pcond")
            for line in mod.pytest_terminal_summary_lines():
                terminalreporter.write_line(line)
        if name.endswith("test_render") and getattr(mod, "RESULTS", None):
            terminalreporter.section("render: candela against Radiance references")
            for line in mod.pytest_terminal_summary_lines():
                terminalreporter.write_line(line)
        if name.endswith("test_ambient") and getattr(mod, "RESULTS", None):
            terminalreporter.section("irradiance cache: candela against Radiance references")
            for line in mod.pytest_terminal_summary_lines():
                terminalreporter.write_line(line)
        if name.endswith("test_mitsuba") and getattr(mod, "RESULTS", None):
            terminalreporter.section("render: candela against Mitsuba 3 (App. C room)")
            for line in mod.pytest_terminal_summary_lines():
                terminalreporter.write_line(line)
    if not _RECORDS:
        return
    tr = terminalreporter
    tr.section("colour conformance: observed agreement with colour-science")
    tr.write_line("(tol used = max |ours-colour| / (atol + rtol |colour|); <= 1 passes; "
                  "max rel err over |colour| > atol/rtol)")
    tr.write_line(f"{'comparison':44} {'n':>7} {'max rel err':>12} {'max abs err':>12} "
                  f"{'rtol':>8} {'atol':>8} {'tol used':>9}")
    for name, (mr, ma, used, n, rtol, atol) in sorted(_RECORDS.items()):
        tr.write_line(f"{name:44} {n:7d} {mr:12.3e} {ma:12.3e} {rtol:8.1e} {atol:8.1e} {used:9.2e}")
