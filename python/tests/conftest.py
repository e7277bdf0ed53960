"""Shared helpers: the repository, the CLI binary the Python results are checked against."""
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def cli_binary() -> pathlib.Path:
    return pathlib.Path(os.environ.get("SAFETHROW_BIN", REPO / "target" / "release" / "safethrow"))


@pytest.fixture(scope="session")
def cli():
    exe = cli_binary()
    if not exe.exists():
        pytest.fail(f"{exe} is missing: build it with `cargo build --release` (or set SAFETHROW_BIN)")

    def run(*args: str) -> str:
        done = subprocess.run([str(exe), *args], capture_output=True, text=True, cwd=REPO)
        if done.returncode != 0:
            raise AssertionError(f"safethrow {' '.join(args)} failed: {done.stderr.strip()}")
        return done.stdout

    return run


@pytest.fixture
def small_arena_config(tmp_path):
    """A config whose MJCF gives MuJoCo a 16 KiB arena: too small for one step, so mj_step
    raises a real MuJoCo error (mj_stackAlloc: out of memory)."""
    mjcf = tmp_path / "mjcf"
    mjcf.mkdir()
    for src in (REPO / "mjcf").rglob("*.xml"):
        dst = mjcf / src.relative_to(REPO / "mjcf")
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_text(src.read_text())
    milk = mjcf / "throw_milk.xml"
    milk.write_text(milk.read_text().replace('<include file="scene.xml"/>', '<size memory="16K"/>\n  <include file="scene.xml"/>'))
    cfg = tmp_path / "small_arena.json"
    cfg.write_text('{"mjcf_dir": "%s"}' % mjcf)
    return cfg
