"""The app's pure parts: the run scanner, the queue's plan and the packaging of ``tui/``."""

from __future__ import annotations

import json
from pathlib import Path

from tui_fixtures import make_gallery

from rbsl_lab.tui.model import RunScanner


def test_scanner_rereads_only_what_changed(tmp_path: Path) -> None:
    make_gallery(tmp_path)
    scanner = RunScanner(tmp_path)
    first = {r.key: r for r in scanner.scan()}
    run_dir = tmp_path / "gofar_reach_0.1-0.9_s0"
    with (run_dir / "metrics.jsonl").open("a") as f:
        f.write(json.dumps({"kind": "eval", "cycle": 6, "eval/success": 0.9, "eval/cost_return": 1.5}) + "\n")
    second = {r.key: r for r in scanner.scan()}
    assert first["gofar_reach_0.1-0.9_s0"].success == 0.5
    assert (second["gofar_reach_0.1-0.9_s0"].success, second["gofar_reach_0.1-0.9_s0"].eval_label) == (0.9, "cycle 6")
    assert {k: v for k, v in second.items() if k != "gofar_reach_0.1-0.9_s0"} == {
        k: v for k, v in first.items() if k != "gofar_reach_0.1-0.9_s0"
    }
