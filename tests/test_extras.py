"""The light core install and its extras: the core imports without any extra, and a
capability whose extra is missing says so in one line naming the ``pip install``."""

import ast
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from frugalrl.core.errors import InputError
from frugalrl.core.extras import EXTRAS, MissingExtraError, needs_extra, require

ROOT = Path(__file__).resolve().parents[1]
ENVS = ROOT / "src" / "frugalrl" / "envs"
HIDDEN = ("mujoco", "dm_control", "shimmy", "ray", "tensorboardX", "mlxtend", "minari")

# Runs in a fresh interpreter: `None` in sys.modules makes `import NAME` fail as if the
# module were not installed, without touching this test process.
PRELUDE = "import sys\nfor _n in {hidden!r}:\n    sys.modules[_n] = None\n"


def _run_hidden(code: str, hidden: tuple[str, ...] = HIDDEN) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", PRELUDE.format(hidden=hidden) + code],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )


def test_the_core_imports_without_any_extra():
    code = (
        "import frugalrl, frugalrl.bandits, frugalrl.represent, frugalrl.offline\n"
        "import frugalrl.envs, frugalrl.agents, frugalrl.loop, frugalrl.explore\n"
        "import frugalrl.runner, frugalrl.cli.main\n"
        "import gymnasium\n"
        "from frugalrl.envs import make_env\n"
        "env = make_env('frugalrl/GridWorld-v0', seed=0)\n"
        "env.close()\n"
        "print('ok')\n"
    )
    out = _run_hidden(code)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "ok"


@pytest.mark.parametrize(
    "module,extra",
    [
        ("frugalrl.envs.dmc_explore", "dmc"),
        ("frugalrl.envs.hallway", "mujoco"),
        ("frugalrl.envs.pointmass", "mujoco"),
        ("frugalrl.envs.reacher", "mujoco"),
        ("frugalrl.envs.seven_dof", "mujoco"),
    ],
)
def test_importing_a_module_whose_extra_is_missing_names_the_extra(module, extra):
    code = (
        "from frugalrl.core.extras import MissingExtraError\n"
        "try:\n"
        f"    import {module}\n"
        "except MissingExtraError as err:\n"
        "    assert isinstance(err, ImportError) and err.extra == " + repr(extra) + "\n"
        "    print(err)\n"
    )
    out = _run_hidden(code)
    assert out.returncode == 0, out.stderr
    assert (
        out.stdout.strip() == f"{module} needs the {extra} extra: pip install 'frugalrl[{extra}]'"
    )


def test_make_env_without_the_extra_raises_one_line_naming_it():
    code = (
        "from frugalrl.core.errors import InputError\n"
        "from frugalrl.envs import dmc_ids, make_env\n"
        "for env_id in ('dmc:cartpole-swingup', 'dmc:ball_in_cup-catch_explore',\n"
        "               'frugalrl/Hallway-v0', 'HalfCheetah-v5'):\n"
        "    try:\n"
        "        make_env(env_id)\n"
        "    except InputError as err:\n"
        "        print(err)\n"
        "try:\n"
        "    dmc_ids()\n"
        "except InputError as err:\n"
        "    print(err)\n"
    )
    out = _run_hidden(code)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines() == [
        "env: 'dmc:cartpole-swingup' needs the dmc extra: pip install 'frugalrl[dmc]'",
        "env: 'dmc:ball_in_cup-catch_explore' needs the dmc extra: pip install 'frugalrl[dmc]'",
        "env: 'frugalrl/Hallway-v0' needs the mujoco extra: pip install 'frugalrl[mujoco]'",
        "env: 'HalfCheetah-v5' needs the mujoco extra: pip install 'frugalrl[mujoco]'",
        "listing the DeepMind Control ids needs the dmc extra: pip install 'frugalrl[dmc]'",
    ]


def test_the_cli_prints_one_line_and_no_traceback_for_a_missing_extra(tmp_path):
    code = (
        "from frugalrl.cli.main import main\n"
        "raise SystemExit(main(['train', 'sac', '--env', 'dmc:cartpole-swingup',\n"
        f"    '--steps', '10', '--out', {str(tmp_path / 'run')!r}, '--no-progress']))\n"
    )
    out = _run_hidden(code)
    assert out.returncode == 2, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, out.stderr
    assert "needs the dmc extra: pip install 'frugalrl[dmc]'" in lines[0]
    assert "Traceback" not in out.stderr


def test_require_imports_or_names_the_extra(monkeypatch):
    assert require("json", "ray", what="x").__name__ == "json"
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(MissingExtraError) as info:
        require("ray", "ray", what="--backend ray")
    err = info.value
    assert isinstance(err, ImportError) and isinstance(err, InputError) and err.extra == "ray"
    assert str(err) == "--backend ray needs the ray extra: pip install 'frugalrl[ray]'"
    assert err.__suppress_context__  # raised `from None`: no chained traceback


def test_a_broken_install_keeps_its_cause_on_the_same_line(tmp_path, monkeypatch):
    pkg = tmp_path / "frugalrl_broken_extra"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("import frugalrl_not_installed_dependency\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(MissingExtraError) as info:
        require("frugalrl_broken_extra", "mujoco", what="m")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("m needs the mujoco extra: pip install 'frugalrl[mujoco]' (")
    assert "frugalrl_not_installed_dependency" in message


def test_needs_extra_turns_an_import_error_into_the_one_line(monkeypatch):
    monkeypatch.setitem(sys.modules, "tensorboardX", None)
    with pytest.raises(
        MissingExtraError, match=r"^w needs the tb extra: pip install 'frugalrl\[tb\]'$"
    ):
        with needs_extra("tb", what="w"):
            import tensorboardX  # noqa: F401
    with needs_extra("tb", what="w"):
        pass
    with pytest.raises(InputError, match="unknown 'nope'"):
        require("json", "nope", what="x")


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
    return found


def test_make_and_dmc_explore_no_longer_import_each_other():
    assert "frugalrl.envs.dmc_explore" not in _imports(ENVS / "make.py")
    assert "frugalrl.envs.make" not in _imports(ENVS / "dmc_explore.py")
    shared = _imports(ENVS / "_dmc.py")
    assert not any(m.startswith(("dm_control", "shimmy", "mujoco", "frugalrl")) for m in shared)


def test_the_moved_names_are_still_importable_where_they_were():
    from frugalrl.envs import _dmc
    from frugalrl.envs.make import DMC_PREFIX, headless_gl

    assert DMC_PREFIX == "dmc:" and headless_gl is _dmc.headless_gl
    pytest.importorskip("dm_control")
    from frugalrl.envs import dmc_explore as de

    assert de.GYM_IDS is _dmc.GYM_IDS and de.EXPLORE_TASKS is _dmc.EXPLORE_TASKS
    assert de.ORIGINAL_OF is _dmc.ORIGINAL_OF and de.explore_ids is _dmc.explore_ids
    assert de.EXPLORE_SUFFIX == "_explore"
    assert tuple(de._BUILDERS) == de.EXPLORE_TASKS == tuple(de.GYM_IDS)


def test_pyproject_extras_match_the_modules_that_need_them():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = " ".join(project["dependencies"]).lower()
    for heavy in ("mujoco", "dm_control", "shimmy", "ray", "tensorboardx", "mlxtend", "minari"):
        assert heavy not in core, f"{heavy} is in the core install"
    extras = project["optional-dependencies"]
    assert set(EXTRAS) <= set(extras)
    assert extras["all"] == [f"frugalrl[{','.join(EXTRAS)}]"]
    assert "frugalrl[all]" in extras["test"]  # CI installs [test]: every extra is tested
    assert extras["tensorboard"] == extras["tb"]  # the old name still works


def test_readme_quick_start_installs_what_it_runs():
    readme = (ROOT / "README.md").read_text()
    block = readme.split("## Quick start", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    assert block.splitlines() == [
        'pip install ".[all]" && frugalrl reproduce --scale quick',
        'pip install ".[test]" && python -m pytest -q',
    ]
    ci = (ROOT / ".ci" / "run").read_text()
    assert 'pip install --quiet ".[test]"' in ci and "python -m pytest -q" in ci
