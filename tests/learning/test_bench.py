import json

import pytest

from robopatient.cli import main


@pytest.mark.slow
def test_bench_json_and_plots(participants_dir, tmp_path, capsys):
    files = [str(participants_dir / "S4_Male.additive.json"), str(participants_dir / "S6_Male.interaction.json")]
    code = main(["bench", "learn", "--participants", *files, "--agents", "interactive,random,thompson,paper",
                 "--trials", "40", "--reps", "3", "--seed", "1", "--json", "--plot", str(tmp_path)])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["agents"]) == {"interactive", "random", "thompson", "paper"}
    for name, a in out["agents"].items():
        lo, hi = a["ci95"]
        assert lo <= a["mean_normalized_score"] <= hi
        assert set(a["per_participant"]) == {"S4_Male.additive", "S6_Male.interaction"}
        for p in a["per_participant"].values():
            assert 0.0 <= p["random_p"] < p["oracle_p"] <= 1.0 and p["reps"] == 3
            assert 0.0 <= p["p_stop"] <= 1.0
        assert a["act_ms_median"] > 0
    assert out["agents"]["interactive"]["update_ms_median"] > 0
    assert out["agents"]["random"]["update_ms_median"] is None  # random never updates
    for png in out["run"]["plots"]:
        with open(png, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_bench_results_do_not_depend_on_workers(participants_dir, capsys):
    args = ["bench", "learn", "--participants", str(participants_dir / "S5_Male.additive.json"),
            "--agents", "thompson", "--trials", "30", "--reps", "4", "--json"]
    assert main(args + ["--workers", "1"]) == 0
    one = json.loads(capsys.readouterr().out)["agents"]["thompson"]
    assert main(args + ["--workers", "2"]) == 0
    two = json.loads(capsys.readouterr().out)["agents"]["thompson"]
    assert one["mean_normalized_score"] == two["mean_normalized_score"]


def test_bench_table_output(participants_dir, capsys):
    assert main(["bench", "learn", "--participants", str(participants_dir / "S5_Female.additive.json"),
                 "--agents", "random", "--trials", "20", "--reps", "2"]) == 0
    out = capsys.readouterr().out
    assert "S5_Female.additive" in out and "random" in out and "P(stop)" in out


@pytest.mark.parametrize("argv, fragment", [
    (["--agents", "ppo"], "unknown agent(s) ['ppo']"),
    (["--reps", "0"], "must be >= 1"),
])
def test_bench_bad_arguments(tmp_path, capsys, argv, fragment):
    p = tmp_path / "p.json"
    p.write_text("{}")
    assert main(["bench", "learn", "--participants", str(p), *argv]) == 2
    assert fragment in capsys.readouterr().err


def test_bench_bad_preset_is_reported_before_running(tmp_path, participants_dir, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[learning.interactive]\nwindow = 1\nupdate_every = 4\n")
    assert main(["bench", "learn", "--participants", str(participants_dir), "--agents", "interactive",
                 "--workers", "2", "--config", str(cfg)]) == 2
    assert ("learning.interactive.window, learning.interactive.update_every: a window of 1 must be 0 or "
            ">= update_every (4)") in capsys.readouterr().err


def test_bench_bad_participant_file_names_it(tmp_path, capsys):
    p = tmp_path / "broken.json"
    p.write_text('{"schema": "robopatient.participant/1"}')
    assert main(["bench", "learn", "--participants", str(p), "--reps", "1"]) == 2
    err = capsys.readouterr().err
    assert "broken.json" in err and "'id': missing" in err
    assert main(["bench", "learn", "--participants", str(tmp_path / "none"), "--reps", "1"]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_lopo_scores_each_participant_with_a_prior_that_holds_nobody_of_that_person(participants_dir):
    from robopatient.learning import load_participant
    from robopatient.learning.participants import participant_files
    from robopatient.learning.prior import held_out_priors, prior_from_paths
    prior = prior_from_paths([str(participants_dir)])
    participants = [load_participant(f) for f in participant_files([participants_dir])]
    assert prior.persons == ["S4", "S5", "S6"]
    for p, fold in zip(participants, held_out_priors(prior, participants)):
        person = p.id.split("_")[0]
        assert fold.persons == sorted({"S4", "S5", "S6"} - {person})
        assert all(m.person != person for m in fold.members)
    with pytest.raises(ValueError, match="nobody but S4"):
        held_out_priors(prior_from_paths([str(participants_dir / "S4_Male.additive.json")]), participants[:1])


@pytest.mark.slow
def test_bench_lopo_json_has_prior_agents_sample_efficiency_and_ppo_diagnostics(participants_dir, capsys):
    files = [str(participants_dir / "S4_Male.additive.json"), str(participants_dir / "S5_Male.additive.json")]
    assert main(["bench", "learn", "--participants", *files, "--agents", "interactive,thompson,random",
                 "--cv", "lopo", "--trials", "40", "--reps", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out["agents"]) == ["interactive", "thompson", "random", "interactive+prior", "thompson+prior"]
    assert out["run"]["cv"] == "lopo" and out["run"]["prior"]["persons"] == ["S4", "S5"]
    for a in out["agents"].values():
        for key in ("first30", "last30"):
            lo, hi = a[f"{key}_ci95"]
            assert lo <= a[f"{key}_normalized_score"] <= hi
        assert 0.0 <= a["p_near_best"] <= 1.0
    for name in ("interactive", "interactive+prior"):
        diag = out["agents"][name]["ppo_diagnostics"]
        assert set(diag["mean"]) == {"approx_kl", "clip_fraction", "entropy", "policy_loss", "value_loss"}
        assert diag["mean"]["approx_kl"] >= 0 and 0 <= diag["mean"]["clip_fraction"] <= 1
        assert 0 < diag["mean"]["entropy"] <= 2 * 1.3863 + 1e-6  # two heads of 4 levels
        assert len(diag["by_update"]["approx_kl"]) == 40  # one update per answer
    assert out["agents"]["thompson"]["ppo_diagnostics"] is None


@pytest.mark.parametrize("argv, fragment", [
    (["--agents", "interactive+prior"], "need --prior or --cv lopo"),
    (["--agents", "random+prior", "--cv", "lopo"], "unknown agent(s) ['random+prior']"),
    (["--agents", "interactive", "--cv", "lopo"], "nobody but S4"),
])
def test_bench_prior_arguments(participants_dir, capsys, argv, fragment):
    assert main(["bench", "learn", "--participants", str(participants_dir / "S4_Male.additive.json"),
                 "--reps", "1", *argv]) == 2
    assert fragment in capsys.readouterr().err
