"""Scale: the speed switches (bf16, oneDNN, side threads), Ray sweeps, Minari export/import, TensorBoard files."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from rbsl_lab.algos import onednn
from rbsl_lab.algos.config import resolve_config
from rbsl_lab.algos.nets import Critic, Normalizer, mlp, set_bf16, set_onednn
from rbsl_lab.algos.recovery import sample_negative_actions
from rbsl_lab.data import save
from rbsl_lab.data.catalog import shipped_datasets_dir
from rbsl_lab.data.collect import CollectConfig, collect
from rbsl_lab.errors import InvalidOptionError
from rbsl_lab.runs import read_metrics
from rbsl_lab.sweep import plan, run_sweep
from rbsl_lab.train import resume, train

OPTIONAL = ("ray", "minari", "h5py", "tensorboard")


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Small Reach datasets (16 expert + 16 random episodes) in the shipped layout."""
    d = tmp_path_factory.mktemp("data")
    save(collect(CollectConfig(task="reach", policy="expert", episodes=16, seed=0)), d / "reach_expert.npz")
    save(collect(CollectConfig(task="reach", policy="random", episodes=16, seed=1)), d / "reach_random.npz")
    return d


def test_core_imports_none_of_the_optional_extras() -> None:
    code = (
        "import sys, json\n"
        "import rbsl_lab, rbsl_lab.train, rbsl_lab.sweep, rbsl_lab.sweep_ray, rbsl_lab.data.minari_io\n"
        "import rbsl_lab.tensorboard_log, rbsl_lab.cli\n"
        "from rbsl_lab.cli import build_parser; build_parser()\n"
        f"print(json.dumps([m for m in {OPTIONAL!r} if m in sys.modules]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == []


# --- bf16 and side threads -------------------------------------------------------------------


def test_bf16_mlp_keeps_float32_weights_and_outputs_and_changes_the_floats(one_torch_thread: None) -> None:
    torch.manual_seed(0)
    net = mlp(41, 1, 256, 3)
    x = torch.randn(64, 41)
    y32 = net(x)
    set_bf16(net, True)
    y16 = net(x)
    assert y16.dtype == torch.float32 and all(p.dtype == torch.float32 for p in net.parameters())
    assert not torch.equal(y16, y32)
    # bf16 keeps ~3 significant digits through three layers: close to the float32 values
    assert torch.allclose(y16, y32, atol=0.05 * float(y32.detach().abs().max()))
    y16.sum().backward()
    assert all(p.grad is not None and p.grad.dtype == torch.float32 for p in net.parameters())
    set_bf16(net, False)
    assert torch.equal(net(x), y32)


needs_onednn = pytest.mark.skipif(not onednn.available(), reason="this torch build has no oneDNN (MKL-DNN)")


@needs_onednn
def test_onednn_linear_equals_f_linear_with_its_gradients(one_torch_thread: None) -> None:
    torch.manual_seed(5)
    w = torch.randn(256, 41, requires_grad=True)
    b = torch.randn(256, requires_grad=True)
    for shape in ((300, 41), (2, 7, 41)):
        x = torch.randn(*shape, requires_grad=True)
        grads = []
        for fn in (torch.nn.functional.linear, onednn.linear):
            y = fn(x, w, b)
            (y.square() * torch.linspace(-1, 1, 256)).sum().backward()
            assert x.grad is not None and w.grad is not None and b.grad is not None
            grads.append((y.detach(), x.grad.clone(), w.grad.clone(), b.grad.clone()))
            x.grad = w.grad = b.grad = None
        for ref, got in zip(*grads, strict=True):
            assert got.shape == ref.shape
            assert torch.allclose(got, ref, rtol=1e-5, atol=1e-4 * float(ref.abs().max()))
    # no bias, and no gradient asked for the input (a network's first layer)
    x = torch.randn(64, 41)
    y = onednn.linear(x, w)
    y.sum().backward()
    assert torch.allclose(y, x @ w.t(), atol=1e-4) and w.grad is not None
    assert torch.allclose(w.grad, torch.ones(64, 256).t() @ x, atol=1e-3)
    # deterministic: the same inputs, the same floats
    assert torch.equal(onednn.linear(x, w, b), onednn.linear(x, w, b))


@needs_onednn
def test_onednn_mlp_keeps_float32_and_switches_back(one_torch_thread: None) -> None:
    torch.manual_seed(0)
    net = mlp(41, 1, 256, 3)
    x = torch.randn(64, 41)
    y32 = net(x)
    set_onednn(net, True)
    y = net(x)
    assert y.dtype == torch.float32 and torch.allclose(y, y32, rtol=1e-5, atol=1e-5)
    set_onednn(net, False)
    assert torch.equal(net(x), y32)


def test_onednn_without_onednn_is_one_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(onednn, "available", lambda: False)
    with pytest.raises(InvalidOptionError, match="onednn=true needs a torch build with oneDNN"):
        set_onednn(mlp(4, 1, 8, 1), True)
    set_onednn(mlp(4, 1, 8, 1), False)  # switching it off needs nothing


def test_critic_value_on_shared_features_equals_forward(one_torch_thread: None) -> None:
    torch.manual_seed(1)
    obs_norm = Normalizer(torch.randn(10), torch.rand(10) + 0.5)
    goal_norm = Normalizer(torch.randn(3), torch.rand(3) + 0.5)
    critic = Critic(obs_norm, goal_norm, 4, 32, 2)
    o, g, a = torch.randn(8, 10) * 300, torch.randn(8, 3), torch.rand(8, 4)
    assert torch.equal(critic.value(critic.features(o, g), a), critic(o, g, a))
    # the negative actions drawn on shared features are those drawn from (o, g)
    plain = sample_negative_actions(critic, o, g, 10, 4, torch.Generator().manual_seed(4))
    shared = sample_negative_actions(critic, o, g, 10, 4, torch.Generator().manual_seed(4), critic.features(o, g))
    assert torch.equal(plain, shared)


@pytest.mark.parametrize(
    ("algo", "switch"),
    [
        ("rbsl", "bf16"),
        ("wgcsl", "bf16"),
        ("rbsl", "side_threads"),
        pytest.param("rbsl", "onednn", marks=needs_onednn),
        pytest.param("wgcsl", "onednn", marks=needs_onednn),
    ],
)
def test_speed_switch_same_seed_same_metrics_and_resume(
    algo: str, switch: str, data_dir: Path, tmp_path: Path, one_torch_thread: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    products = [0]
    if switch == "onednn":  # count oneDNN's products, to see that the switch reaches every network
        kernel = onednn._product

        def counted(a: torch.Tensor, w: torch.Tensor, bias: torch.Tensor | None) -> torch.Tensor:
            products[0] += 1
            return kernel(a, w, bias)

        monkeypatch.setattr(onednn, "_product", counted)
    overrides: dict[str, Any] = {switch: True}
    cfg = resolve_config(algo, "reach", "0.5-0.5", seed=3, preset="smoke", **overrides)
    train(cfg, tmp_path / "a", data_dir)
    train(cfg, tmp_path / "b", data_dir)
    a = (tmp_path / "a" / "metrics.jsonl").read_text()
    assert a == (tmp_path / "b" / "metrics.jsonl").read_text()
    with pytest.raises(KeyboardInterrupt):
        train(cfg, tmp_path / "killed", data_dir, stop_after=5)
    resume(tmp_path / "killed")
    assert (tmp_path / "killed" / "metrics.jsonl").read_text() == a
    if switch == "onednn":
        # every linear layer's forward and backward went through oneDNN (four networks per
        # side, three products per layer and update); whether its last bits differ from
        # MKL's at the smoke size depends on the CPU, so the floats are not compared
        assert products[0] > 1000
        return
    plain = resolve_config(algo, "reach", "0.5-0.5", seed=3, preset="smoke")
    train(plain, tmp_path / "plain", data_dir)
    same_floats = (tmp_path / "plain" / "metrics.jsonl").read_text() == a
    # side threads only reorder the work (bit-identical); bf16 changes the floats
    assert same_floats == (switch == "side_threads")


# --- TensorBoard ------------------------------------------------------------------------------


def _scalars_from_jsonl(run_dir: Path) -> dict[str, list[tuple[int, float]]]:
    out: dict[str, list[tuple[int, float]]] = {}
    for m in read_metrics(run_dir):
        for k, v in m.items():
            if k not in ("kind", "cycle", "updates"):
                out.setdefault(k, []).append((int(m["updates"]), float(np.float32(v))))
    return out


def test_event_files_hold_the_logged_scalars_also_after_a_resume(data_dir: Path, tmp_path: Path) -> None:
    pytest.importorskip("tensorboard", reason="the tensorboard extra is not installed (pip install .[tensorboard])")
    from rbsl_lab.tensorboard_log import read_scalars

    cfg = resolve_config("rbsl", "reach", "0.5-0.5", seed=2, preset="smoke", tensorboard=True)
    train(cfg, tmp_path / "full", data_dir)
    expected = _scalars_from_jsonl(tmp_path / "full")
    assert "eval/success" in expected and "loss/q_c" in expected
    assert read_scalars(tmp_path / "full") == expected
    # killed after cycle 5 (lines for cycle 4 written past the cycle-3 checkpoint), then resumed
    with pytest.raises(KeyboardInterrupt):
        train(cfg, tmp_path / "killed", data_dir, stop_after=5)
    resume(tmp_path / "killed")
    assert read_scalars(tmp_path / "killed") == expected


def test_cli_train_tensorboard_flag(data_dir: Path, tmp_path: Path) -> None:
    pytest.importorskip("tensorboard", reason="the tensorboard extra is not installed (pip install .[tensorboard])")
    from rbsl_lab.cli import main

    run = tmp_path / "run"
    args = ["train", "--algo", "gcsl", "--task", "reach", "--mix", "0.5-0.5", "--preset", "smoke"]
    assert main([*args, "--out", str(run), "--data-dir", str(data_dir), "--tensorboard"]) == 0
    assert json.loads((run / "config.json").read_text())["tensorboard"] is True
    assert len(list(run.glob("events.out.tfevents.*"))) == 1


# --- Minari -----------------------------------------------------------------------------------


def test_minari_round_trip_of_a_shipped_dataset_is_byte_exact(tmp_path: Path) -> None:
    minari = pytest.importorskip("minari", reason="the minari extra is not installed (pip install .[minari])")
    pytest.importorskip("h5py", reason="minari's HDF5 backend is not installed (pip install .[minari])")
    from rbsl_lab.cli import main
    from rbsl_lab.data import load

    src = shipped_datasets_dir() / "reach_random.npz"
    root = tmp_path / "minari"
    assert main(["datasets", "export", "--format", "minari", str(src), "--out", str(root)]) == 0
    dataset_id = "rbsl_lab/FetchReachObstacle/reach_random-v0"
    back = tmp_path / "back" / "reach_random.npz"
    assert main(["datasets", "import", "--format", "minari", str(root), "--id", dataset_id, "--out", str(back)]) == 0
    assert back.read_bytes() == src.read_bytes()
    assert back.with_suffix(".json").read_bytes() == src.with_suffix(".json").read_bytes()
    # exporting again, or importing onto an existing file, refuses (exit 2) and changes nothing
    assert main(["datasets", "export", "--format", "minari", str(src), "--out", str(root)]) == 2
    assert main(["datasets", "import", "--format", "minari", str(root), "--id", dataset_id, "--out", str(back)]) == 2
    assert back.read_bytes() == src.read_bytes()

    # what a Minari user sees
    ds = load(src)
    import os

    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        m = minari.load_dataset(dataset_id)
        assert m.total_episodes == ds.n_episodes and m.total_steps == ds.n_transitions
        assert m.spec.env_spec is not None and m.spec.env_spec.id == ds.spec.env_id
        ep = next(iter(m.iterate_episodes([7])))
    finally:
        del os.environ["MINARI_DATASETS_PATH"]
    np.testing.assert_array_equal(ep.observations["observation"], ds.o[7])
    np.testing.assert_array_equal(ep.observations["desired_goal"][:-1], ds.g[7])
    np.testing.assert_array_equal(ep.actions, ds.u[7])
    np.testing.assert_array_equal(ep.rewards, ds.r[7])
    np.testing.assert_array_equal(ep.infos["cost"][1:], ds.c[7])
    assert not ep.terminations.any() and ep.truncations[-1] and not ep.truncations[:-1].any()


# --- Ray --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def local_ray() -> Iterator[Any]:
    import os

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    ray = pytest.importorskip("ray", reason="the ray extra is not installed (pip install .[ray]); .ci/run installs it")
    ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    yield ray
    ray.shutdown()


def _metrics(root: Path) -> dict[str, str]:
    return {p.parent.name: p.read_text() for p in sorted(root.glob("*/metrics.jsonl"))}


def test_ray_sweep_equals_the_local_pool_resumes_and_reports_failures(
    local_ray: Any, data_dir: Path, tmp_path: Path
) -> None:
    from rbsl_lab.sweep_ray import run_sweep_ray

    def grid(out: Path) -> list[Any]:
        return plan(["wgcsl", "rbsl"], ["reach"], ["0.5-0.5"], [0], "smoke", "paper", out)

    run_sweep(grid(tmp_path / "pool"), 2, data_dir)
    pool = _metrics(tmp_path / "pool")
    assert len(pool) == 2

    # shared files; the rbsl run was killed before (resumed by its task)
    items = grid(tmp_path / "shared")
    with pytest.raises(KeyboardInterrupt):
        train(items[1].cfg, items[1].run_dir, data_dir, stop_after=5)
    done, failed = run_sweep_ray(items, data_dir)
    assert len(done) == 2 and failed == []
    assert _metrics(tmp_path / "shared") == pool

    # files copied back per run
    done, failed = run_sweep_ray(grid(tmp_path / "copy"), data_dir, files="copy")
    assert len(done) == 2 and failed == []
    assert _metrics(tmp_path / "copy") == pool
    assert (tmp_path / "copy" / "rbsl_reach_0.5-0.5_s0" / "summary.json").exists()
    # a finished sweep has nothing to do
    assert run_sweep_ray(grid(tmp_path / "copy"), data_dir, files="copy") == ([], [])

    # a run whose data are missing fails; the other one finishes
    mixed = plan(["gcsl"], ["reach", "push"], ["0.5-0.5"], [0], "smoke", "paper", tmp_path / "mixed")
    done, failed = run_sweep_ray(mixed, data_dir)
    assert [s["task"] for s in done] == ["reach"]
    assert [f.item.cfg.task for f in failed] == ["push"] and "no such dataset" in failed[0].error


# --- a missing extra is one clear error ---------------------------------------------------------


def test_missing_extras_are_one_clear_error_and_write_nothing(
    data_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from rbsl_lab.cli import main

    for name in ("ray", "minari", "torch.utils.tensorboard"):
        monkeypatch.setitem(sys.modules, name, None)  # import fails as if not installed
    run = tmp_path / "run"
    args = ["train", "--algo", "gcsl", "--task", "reach", "--mix", "0.5-0.5", "--preset", "smoke", "--tensorboard"]
    assert main([*args, "--out", str(run), "--data-dir", str(data_dir)]) == 2
    assert not run.exists()
    sweep = ["sweep", "--algos", "gcsl", "--tasks", "reach", "--mixes", "0.5-0.5", "--seeds", "0", "--preset", "smoke"]
    assert main([*sweep, "--backend", "ray", "--out", str(tmp_path / "grid"), "--data-dir", str(data_dir)]) == 2
    src = shipped_datasets_dir() / "reach_random.npz"
    assert main(["datasets", "export", "--format", "minari", str(src), "--out", str(tmp_path / "m")]) == 2
    errors = [line for line in capsys.readouterr().err.splitlines() if line.startswith("rbsl-lab: error:")]
    assert len(errors) == 3
    assert "rbsl_lab[tensorboard]" in errors[0] and "rbsl_lab[ray]" in errors[1] and "rbsl_lab[minari]" in errors[2]
    assert not (tmp_path / "m").exists() and not any((tmp_path / "grid").glob("*/metrics.jsonl"))


# --- the kept heap (rbsl_lab.heap) -----------------------------------------------------------

_FAULTS = """
import json, resource, sys, torch
from rbsl_lab.heap import keep_freed_memory
kept = keep_freed_memory()
def round_():  # an update's pattern: many blocks above glibc's 128 KiB threshold, all freed
    xs = [torch.ones(256 * 1024) for _ in range(32)]  # 1 MiB each
    del xs
round_()
f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(10):
    round_()
print(json.dumps([kept, (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0) / 10]))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt (Linux only)")
def test_kept_heap_stops_the_page_faults_of_freed_blocks() -> None:
    import os

    runs = []
    for keep in ("1", "0"):
        env = {**os.environ, "RBSL_LAB_KEEP_HEAP": keep, "OMP_NUM_THREADS": "1"}
        proc = subprocess.run([sys.executable, "-c", _FAULTS], capture_output=True, text=True, env=env, timeout=120)
        assert proc.returncode == 0, proc.stderr
        runs.append(json.loads(proc.stdout))
    (kept, kept_faults), (off, off_faults) = runs
    assert (kept, off) == (True, False)
    # glibc's defaults hand the freed 32 MiB back and fault fresh pages in every round (840-1,700
    # faults a round on this machine's kernel, 4 KiB pages, THP on madvise); the kept heap
    # reuses its pages (~25)
    assert kept_faults < 200
    assert off_faults > 4 * kept_faults
