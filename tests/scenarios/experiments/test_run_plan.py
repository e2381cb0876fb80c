"""The run plan (scenarios/experiments/run_plan.py): controller names in any case."""

from scenarios.experiments.run_plan import check_run_plan


def test_controller_names_are_taken_in_any_case():
    names = check_run_plan([" Passive", "SKYHOOK"], 1.0, None, 3e4, 0.1)
    assert names == ("passive", "skyhook")
