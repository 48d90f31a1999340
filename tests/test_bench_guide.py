"""``dualtip bench guide``: a small, fast run produces the JSON fields."""

import json

import pytest
from dualtip.supervisor.cli.main import main

FIELDS = {"tip", "name", "rms_nm", "median_abs_nm", "p95_nm", "bias_nm", "crlb_nm",
          "crlb_ratio", "crlb_model_nm", "crlb_model_ratio", "time_to_localise_s",
          "failures"}


def test_bench_guide_json_has_the_figures_per_tip_and_estimator(capsys):
    status = main(["bench", "guide", "--tip", "I", "--trials", "1", "--estimator",
                   "known_radius", "--d", "300 nm", "--json"])
    assert status == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    (row,) = result["estimators"]
    assert set(row) >= FIELDS
    assert (row["tip"], row["name"], row["failures"]) == ("I", "known_radius", 0)
    assert row["crlb_nm"] > 0 and row["rms_nm"] >= 0
    # the drifting model's bound has more nuisances (radius, height, the walk): never lower
    assert row["crlb_model_nm"] > row["crlb_nm"]
    assert row["crlb_model_ratio"] == pytest.approx(row["rms_nm"] / row["crlb_model_nm"])
    assert result["d_m"] == pytest.approx(300e-9)


def test_bench_guide_refuses_an_unknown_estimator(capsys):
    assert main(["bench", "guide", "--estimator", "nonesuch"]) == 2
    assert "nonesuch" in capsys.readouterr().err


def test_bench_guide_reports_its_switches_and_sim_overrides(capsys):
    status = main(["bench", "guide", "--tip", "II", "--trials", "1", "--estimator",
                   "known_radius", "--no-compensation", "--sim", "piezotube.drift=0 nm/s",
                   "--sim", "sample_drift=0", "--json"])
    assert status == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["compensation"] is False
    assert result["sim_overrides"] == {"piezotube": {"drift": "0 nm/s"}, "sample_drift": 0}
    assert result["estimators"][0]["failures"] == 0


def test_bench_guide_refuses_a_sim_override_without_a_value(capsys):
    assert main(["bench", "guide", "--sim", "sample_drift"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err


def test_bench_guide_runs_a_list_of_estimators_on_the_same_seeds(capsys):
    status = main(["bench", "guide", "--tip", "I", "--trials", "1", "--estimator",
                   "drifting,algebraic", "--json"])
    assert status == 0
    rows = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["estimators"]
    assert [row["name"] for row in rows] == ["drifting", "algebraic"]
    # the same trial: the same points, so the same bounds
    assert rows[0]["crlb_nm"] == rows[1]["crlb_nm"]


def test_bench_guide_rig_override_sets_the_drifting_priors(capsys):
    """A looser prior on Tip II's height (``--rig``) loosens the bound of the model
    ``drifting`` fits on the same trial (a little: the centre's y hardly depends on the
    height), and the output says what was overridden."""
    rows = {}
    for override in ([], ["--rig", "guide.height_sigma.II=200 nm"]):
        status = main(["bench", "guide", "--tip", "II", "--trials", "1", "--estimator",
                       "drifting", *override, "--json", "-q"])
        assert status == 0
        result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
        rows[bool(override)] = result
    assert rows[True]["rig_overrides"] == {"guide": {"height_sigma": {"II": "200 nm"}}}
    default, loose = (rows[k]["estimators"][0] for k in (False, True))
    assert default["crlb_nm"] == loose["crlb_nm"]
    assert loose["crlb_model_nm"] > default["crlb_model_nm"]


def test_bench_guide_refuses_an_unknown_rig_key(capsys):
    assert main(["bench", "guide", "--trials", "1", "--rig", "guide.nonesuch=1"]) == 2
    err = capsys.readouterr().err
    assert "rig_overrides.guide.nonesuch: unknown key" in err
    assert "Traceback" not in err
