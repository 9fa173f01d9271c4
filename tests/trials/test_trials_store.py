"""Records of finished campaign units: saved atomically, loaded only for the same settings; resumed labelling."""

from __future__ import annotations

import json

from transgrasp.sim.criteria import StageResult, TrialEvaluation
from transgrasp.sim.trial import TrialOutcome
from transgrasp.trials import labels as labels_module
from transgrasp.trials.campaign import SceneTrial
from transgrasp.trials.store import RecordStore, settings_digest


def test_a_record_counts_only_for_the_settings_that_made_it(tmp_path) -> None:
    folder = tmp_path / "records"
    store = RecordStore(folder, "trial", {"seed": 3, "config": {"a": 1}})
    assert store.load(0) is None and not folder.exists()  # nothing saved yet, nothing created
    store.save(0, {"trials": [{"x": 1.5}], "rejected": []})
    assert store.path(0).name == "trial_000000.json"
    assert store.load(0) == {"trials": [{"x": 1.5}], "rejected": []}
    assert RecordStore(folder, "trial", {"config": {"a": 1}, "seed": 3}).load(0) is not None  # key order is no setting
    assert RecordStore(folder, "trial", {"seed": 4, "config": {"a": 1}}).load(0) is None
    assert RecordStore(folder, "labels", {"seed": 3, "config": {"a": 1}}).load(0) is None
    assert settings_digest({"a": 1}) != settings_digest({"a": 2})


def test_damaged_records_are_run_again_and_killed_saves_are_cleared(tmp_path) -> None:
    store = RecordStore(tmp_path, "trial", {})
    store.path(1).write_text('{"kind": "trial", "settings_digest"')  # truncated by hand (saves are atomic)
    assert store.load(1) is None
    store.path(2).write_text(json.dumps({"settings_digest": store.digest, "payload": [1, 2]}))
    assert store.load(2) is None
    staging = tmp_path / ".trial_000003.json.k2j3.json"  # what a save killed by SIGKILL leaves
    staging.write_text("{")
    other = tmp_path / ".trial_000004.json.x9.json"  # another unit's: not this load's to remove
    other.write_text("{")
    assert store.load(3) is None
    assert not staging.exists() and other.exists()


def test_trial_outcome_and_scene_trial_survive_their_records() -> None:
    stages = [StageResult("perception", True), StageResult("grasp", False, "slipped 4.1 mm", {"slip_mm": 4.1})]
    outcome = TrialOutcome(TrialEvaluation(stages, 4.1, float("nan"), None, 2), None, None, 3.25, 0.5, {"mjWARN_X": 1})
    trial = SceneTrial(7, 2, "refined", "gt", {"width_m": 0.05}, outcome, {"scene_s": 0.1, "grasp_s": 0.2})
    record = json.loads(json.dumps(trial.to_record()))
    again = SceneTrial.from_record(record)
    assert again.to_record() == record
    assert again.outcome.evaluation.failed_stage == "grasp" and not again.outcome.success
    assert TrialOutcome.from_record(outcome.to_record()).to_record() == outcome.to_record()


def test_label_scenes_resume_from_their_records(tmp_path, monkeypatch) -> None:
    calls: list[int] = []

    def fake_label_candidates(seed, scenario, k, depth, cfg=None):
        calls.append(seed)
        return [{"group": f"seed{seed}:obj1", "candidate": j, "raw": 0.5, "success": j % 2 == 0} for j in range(k)]

    monkeypatch.setattr(labels_module, "label_candidates", fake_label_candidates)
    records = tmp_path / "records"
    first = labels_module.label_scenes(2, 10, "single", 2, "gt", records=records)
    assert calls == [10, 11]
    whole = labels_module.label_scenes(4, 10, "single", 2, "gt", records=records)
    assert calls == [10, 11, 12, 13]  # scenes 0 and 1 came from their records
    assert whole[: len(first)] == first and len(whole) == 8
    labels_module.label_scenes(4, 10, "single", 3, "gt", records=records)  # other settings: all run again
    assert calls[4:] == [10, 11, 12, 13]
