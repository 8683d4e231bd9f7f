"""The summary ``dtclab run`` prints: a note where the metrics window holds a scheduled change
(its numbers then span more than one operating point), and the speed's rms error with a speed loop."""

from __future__ import annotations

from _cli import SHORT, invoke


def _summary(tmp_path, *sets: str) -> str:
    args = [a for s in sets for a in ("--set", s)]
    code, out, _ = invoke("run", *SHORT, *args, "--out", tmp_path / "run")
    assert code == 0, out
    return " ".join(out.split())


def test_a_torque_step_inside_the_window_is_named_in_a_note(tmp_path):
    out = _summary(tmp_path, "operation.torque_steps=[[0.015, 12.0]]")
    assert "note: the metrics window 0.01–0.02 s contains T* 12 N·m at 0.015 s" in out
    assert "span more than one operating point" in out


def test_steps_before_the_window_or_at_its_edges_give_no_note(tmp_path):
    out = _summary(tmp_path, "operation.torque_steps=[[0.005, 12.0], [0.01, 11.0], [0.02, 9.0]]")
    assert "ripple factor" in out and "note:" not in out


def test_a_speed_loop_run_reports_its_speed_error_and_a_fixed_speed_run_does_not(tmp_path):
    assert "speed rms error" in _summary(tmp_path, "control.speed_control=pi")
    assert "speed rms error" not in _summary(tmp_path)
