"""Fuzzing the dispersion files: a mutated file loads, or fails as one line naming the file.

The shipped scenarios/*.dispersions.toml are mutated by value (a leaf replaced by a list, a
table, a bool, a huge int, NaN, a string, a negative, ... or deleted or misspelt) and by bytes
(flips, inserts, deletions, zeroed blocks, truncation; tests/fuzz_mutations.py). Every case
must load, or raise :class:`~flightsim.campaign.dispersions.DispersionError` with one line that
names the file and is not the loader's last-resort wording ("unexpected ...", a missing check).
What loads must also draw, apply to the aircraft and make its noise and gust tables for two
samples without any error (a delay or a turbulence length drawn absurdly large is clamped,
not an overflow). Hypothesis is derandomized: the same cases run every time.
"""

from __future__ import annotations

import random
import tomllib
import warnings

import pytest
from flightsim.campaign import dispersions as dp
from flightsim.campaign import sample as sp
from fuzz_mutations import FUZZ_SETTINGS, ROOT, SAFETY_NET, mutate_bytes, mutate_value
from hypothesis import given, settings
from hypothesis import strategies as st

FILES = sorted((ROOT / "scenarios").glob("*.dispersions.toml"))


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    from flightsim.scenario.discovery import get

    tmp = tmp_path_factory.mktemp("fuzz-dispersions")
    cases = {}
    files = []
    for p in FILES:
        data = tomllib.loads(p.read_text())
        name = data["scenario"]
        if name not in cases:
            case = get(name).campaign_case()
            cases[name] = (case, sp.prepare(case))
        files.append((p, data, *cases[name]))
    return tmp, files


def _one(corpus, index: int, by_value: bool, rnd: random.Random) -> None:
    tmp, files = corpus
    path, data, case, prep = files[index % len(files)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpy warnings on absurd but finite values
        try:
            if by_value:
                disp = dp.from_dict(mutate_value(data, rnd), case, path)
            else:
                target = tmp / path.name
                target.write_bytes(mutate_bytes(path.read_bytes(), rnd))
                disp = dp.load(target, case)
        except dp.DispersionError as exc:
            msg = str(exc)
            assert SAFETY_NET not in msg, f"a missing check ({path.name}): {msg}"
            assert "\n" not in msg, msg
            assert path.name in msg, f"the message does not name the file: {msg}"
            return
        for k in (0, 1):
            if isinstance(prep, sp.Prepared):
                si = sp.apply(prep, disp, disp.sample(0, k))
                sp.random_inputs(prep, si, 0, k)
            else:  # a stock JSBSim case: the draws turned into its trim's disturbance, delay and noise
                prep.inputs(disp, 0, k)


_CASES = dict(index=st.integers(0, 10**6), by_value=st.booleans(),
              rnd=st.randoms(use_true_random=False))


def test_the_corpus_is_every_shipped_dispersion_file():
    assert len(FILES) >= 7 and all(p.name.endswith(".dispersions.toml") for p in FILES)


@settings(max_examples=400, **FUZZ_SETTINGS)
@given(**_CASES)
def test_mutated_dispersion_files_raise_only_the_loaders_error(corpus, index, by_value, rnd):
    _one(corpus, index, by_value, rnd)


@pytest.mark.slow
@settings(max_examples=5_000, **FUZZ_SETTINGS)
@given(**_CASES)
def test_five_thousand_mutated_dispersion_files_raise_only_the_loaders_error(corpus, index, by_value, rnd):
    _one(corpus, index, by_value, rnd)
