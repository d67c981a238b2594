"""One home per idea: the sensing feature, the paper's numbers, the hidden parameters, the notebook set-up."""

import time

import numpy as np
import pandas as pd
import pytest

import hexlib
from hexlib import atlas, paper, sensing, studies
from hexlib.sensing import FootPhaseFeature, check_chosen_feature, chosen_feature


def test_chosen_feature_is_the_one_every_consumer_senses():
    f = chosen_feature()
    assert (f.measure, f.leg, f.phase_deg, f.stat) == ("z", 2, 340.0, "mean")
    assert f.channel_name == "z_L3_340" == studies.PAPER_FEATURE
    assert studies.PAPER_SENSOR == f
    assert f.channel_name in atlas.CHANNEL_NAMES
    from hexlib.optimize import RobotSwarmObjective

    assert RobotSwarmObjective([hexlib.nominal_robot()], feature=f).feature == f
    with pytest.raises(ValueError, match="FootPhaseFeature"):  # no string alias: the feature is named by its type
        RobotSwarmObjective([hexlib.nominal_robot()], feature="foot_height")
    assert sensing.chosen_feature_provenance()["selected_by"].startswith("notebooks/02_")


def test_check_chosen_feature_refuses_another_selection():
    check_chosen_feature(chosen_feature())
    with pytest.raises(RuntimeError, match="sensing_feature.toml"):
        check_chosen_feature(FootPhaseFeature("z", 0, 90.0))


def test_channel_names_derive_from_the_feature():
    assert FootPhaseFeature("vz", 2, 90.0).channel_name == "vz_L3_90"
    assert FootPhaseFeature("z", 2, 340.0, stat="std").channel_name == "zstd_L3_340"
    assert atlas.Channel(scalar="contact_fraction").name == "contact_fraction"
    with pytest.raises(ValueError, match="exactly one"):
        atlas.Channel()
    with pytest.raises(ValueError, match="exactly one"):
        atlas.Channel(FootPhaseFeature("z", 0, 0.0), scalar="contact_fraction")


def test_paper_values_have_one_home_and_name_bad_keys():
    assert paper.value("fig10.pso_mean_mm_s") == 3.55 and paper.value("fig9.sa_accepted_steps") == 20
    with pytest.raises(ValueError, match="fig10.pso_mean_mm_s"):
        paper.value("fig10.nope")


def test_hidden_parameters_have_one_schema():
    robots = hexlib.sample_swarm(3, np.random.default_rng(0))
    mat, names = atlas.hidden_parameters(robots)
    assert names == tuple(robots[0].hidden_parameters())
    np.testing.assert_array_equal(mat[1], list(robots[1].hidden_parameters().values()))


def test_partial_spearman_removes_a_shared_driver():
    from scipy.stats import spearmanr

    from hexlib.statistics import partial_spearman

    rng = np.random.default_rng(1)
    z = rng.normal(size=400)
    x, y = z + 0.3 * rng.normal(size=400), z + 0.3 * rng.normal(size=400)
    assert spearmanr(x, y).statistic > 0.8
    assert abs(partial_spearman(x, y, z)) < 0.15


def test_notebook_setup_writes_into_its_folders_and_reports(tmp_path, capsys):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hexlib.book import setup

    with pytest.raises(ValueError, match="prefix"):
        setup("5_", tmp_path, tmp_path)
    nb = setup("99_", tmp_path / "fig", tmp_path / "res", precision=2)
    assert pd.get_option("display.precision") == 2 and plt.rcParams["figure.dpi"] == 90
    fig, ax = plt.subplots()
    nb.save(fig, "99_a.png")
    nb.save_csv(pd.DataFrame({"a": [1]}), "99_a.csv")
    assert (tmp_path / "res" / "99_a.csv").read_text() == "a\n1\n"
    nb.report_outputs()
    assert "2 outputs written" in capsys.readouterr().out
    assert 0 <= nb.elapsed_s() < 60 and nb.started_wall <= time.time()
    pd.reset_option("display.precision")


def test_stored_tables_are_refused_for_another_sensing_feature():
    from hexlib.sensing import feature_stamp, stamp_is_current

    assert stamp_is_current(f"abc\n{feature_stamp()}\n", "abc") == (True, "")
    ok, why = stamp_is_current("abc\n", "abc")  # a stamp from before the feature was recorded
    assert not ok and "unrecorded feature" in why
    ok, why = stamp_is_current("abc\nsensing_feature z_L1_90\n", "abc")
    assert not ok and "z_L1_90" in why and "z_L3_340" in why
    assert stamp_is_current(f"xyz\n{feature_stamp()}\n", "abc")[0] is False
    # the committed tables carry the feature: they load
    from hexlib import calibration, claims

    claims.load_simulator_table()
    calibration.load_tables(amendment=1, required={"chosen_point"})


def test_study_cache_version_names_the_feature():
    cfg = studies.study_config(algorithm="pso", pool="d0.0", n_robots=2, n_iter=2)
    assert studies.study_version([cfg]).endswith("|" + chosen_feature().channel_name)
