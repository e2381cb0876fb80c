"""A small tune for the tests: the ideal loop, two training seeds, four trials."""

SMALL_TUNE = {
    "scenario": "iso-c-20",
    "controller": "lqr",
    "mode": "ideal",  # exact state: the quickest closed loops
    "duration": 3.0,
    "train_seeds": [0, 1],
    "test_seeds": [7],
    "trials": 4,
    "seed": 3,
    "search": {"effort": {"low": 0.02, "high": 5.0, "log": True}},
    "constraints": {"tyre_load_increase": 0.10, "travel_limit": 0.1, "force_rms": 6000.0},
}
