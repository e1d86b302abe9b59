"""Fuzzing the loaders in-process: mutated files raise only the project's error types.

Issue 16 item 4. The shipped aircraft (aircraft/*.toml), the plant files of autopilots/data/plants (as
TOML and as JSON) and three small NESC DAVE-ML files are mutated by value (a leaf replaced
by a list, a table, a bool, a huge int, NaN, a string, a negative, ... or deleted or
misspelt) and by bytes (flips, inserts, deletions, zeroed blocks, truncation); the DAVE-ML
files by numbers, identifiers and tags replaced, also through the F-16's aircraft file (the
tape compiler; tests/fuzz_mutations.py). Every case must load, or raise AircraftFileError / PlantFileError
/ DaveMLError with one line naming the file and not the loaders' last-resort wording
("unexpected ...", which would mean a check is missing). Hypothesis is derandomized: the
same cases run every time. ``tools/fuzz_loaders.py`` counts escapes over a seeded run.
"""

from __future__ import annotations

import random
import warnings

import pytest
from fuzz_mutations import ERRORS, FUZZ_SETTINGS, SAFETY_NET, run_case, setup
from hypothesis import given, settings
from hypothesis import strategies as st


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fuzz")
    return tmp, setup(tmp)


def _one(corpus, index: int, by_value: bool, rnd: random.Random) -> None:
    tmp, files = corpus
    kind, path = files[index % len(files)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy/control warnings on absurd but finite values
        try:
            run_case(kind, path, by_value, rnd, tmp)
        except ERRORS[kind] as exc:
            msg = str(exc)
            assert SAFETY_NET not in msg, f"a missing check ({kind} {path.name}): {msg}"
            assert "\n" not in msg, msg
            named = "f16.toml" if kind == "daveml-aircraft" else path.name
            assert named in msg, f"the message does not name the file: {msg}"


_CASES = dict(index=st.integers(0, 10**6), by_value=st.booleans(),
              rnd=st.randoms(use_true_random=False))


@settings(max_examples=500, **FUZZ_SETTINGS)
@given(**_CASES)
def test_mutated_files_raise_only_the_loaders_errors(corpus, index, by_value, rnd):
    _one(corpus, index, by_value, rnd)


@pytest.mark.slow
@settings(max_examples=10_000, **FUZZ_SETTINGS)
@given(**_CASES)
def test_ten_thousand_mutated_files_raise_only_the_loaders_errors(corpus, index, by_value, rnd):
    _one(corpus, index, by_value, rnd)
