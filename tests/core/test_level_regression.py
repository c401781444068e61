"""The level suite's regression check (benchmarks/level_regression.py): a rise of more than
2 points in any row's error fails, and the recorded table covers every level the suite
builds, the closed pillared ones included. Plain JSON: no Blender."""

import importlib.util
import json
import pathlib

import indirect_spotlights

ROOT = pathlib.Path(indirect_spotlights.__file__).parent
_SPEC = importlib.util.spec_from_file_location(
    "level_regression", ROOT / "benchmarks" / "level_regression.py")
level_regression = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(level_regression)


def _row(scene="basilica", method="spots", error=0.30, energy=1.0):
    return {"scene": scene, "method": method, "resolution": 256, "error": error,
            "energy": energy, "truth_noise": 0.02, "lights": 10, "texels": 500}


def test_a_rise_over_two_points_fails_and_one_under_passes():
    recorded = [_row(error=0.30)]
    worse, _, new = level_regression.regressions(recorded, [_row(error=0.321)])
    assert len(worse) == 1 and "30.0% -> 32.1%" in worse[0] and not new
    worse, _, _ = level_regression.regressions(recorded, [_row(error=0.319)])
    assert worse == []
    worse, _, _ = level_regression.regressions(recorded, [_row(error=0.10)])
    assert worse == []


def test_energy_moving_away_from_one_is_warned_of_not_failed():
    recorded = [_row(energy=1.01)]
    worse, drifted, _ = level_regression.regressions(recorded, [_row(energy=0.97)])
    assert worse == drifted == []  # 3% off against 1% off: within the allowed 3 points more
    worse, drifted, _ = level_regression.regressions(recorded, [_row(energy=1.05)])
    assert worse == [] and len(drifted) == 1 and "energy 1.010 -> 1.050" in drifted[0]


def test_rows_of_another_resolution_or_method_are_new_not_compared():
    recorded = [_row()]
    other = dict(_row(error=0.9), resolution=128)
    worse, _, new = level_regression.regressions(recorded, [other, _row(method="area")])
    assert worse == [] and len(new) == 2


def test_recording_replaces_rows_of_the_same_key(tmp_path):
    rows = level_regression.recorded_with([_row(error=0.5), _row(scene="castle")],
                                          [_row(error=0.2)])
    assert [(row["scene"], row["error"]) for row in rows] == [("basilica", 0.2),
                                                              ("castle", 0.3)]


def test_the_cli_exits_1_on_a_regression_and_2_on_a_missing_file(tmp_path, capsys):
    recorded, results = tmp_path / "recorded.json", tmp_path / "results.json"
    recorded.write_text(json.dumps({"rows": [_row(error=0.2)]}))
    results.write_text(json.dumps({"rows": [_row(error=0.25)]}))
    assert level_regression.main([str(results), "--recorded", str(recorded)]) == 1
    assert "REGRESSION basilica spots RSM 256" in capsys.readouterr().out
    try:
        level_regression.main([str(tmp_path / "none.json"), "--recorded", str(recorded)])
    except SystemExit as stop:
        assert stop.code == 2
    else:
        raise AssertionError("a missing results file must exit 2")


def test_the_recorded_table_holds_every_level_and_default_method():
    recorded = json.loads((ROOT / "docs" / "levels-recorded.json").read_text())["rows"]
    held = {(row["scene"], row["method"]) for row in recorded if row["resolution"] == 256}
    scenes = ("cornell", "interior", "outdoor", "samurai", "nave", "storeys", "hall",
              "cloister", "basilica", "castle")
    for scene in scenes:
        for method in ("thesis", "spots", "area", "spots-on", "area-on"):
            assert (scene, method) in held, (scene, method)
