"""Fuzzing the readers: mutated bytes of small valid logs of every format (CSV,
Parquet, MCAP with ROS 2 / JSON / ROS 1 messages, ROS 1 bag, ROS 2 .db3 and its
metadata.yaml, Racelogic VBO) go through ``yawq analyse``'s path (read_log → analyse → summary,
criteria, Markdown, annotated table) and ``inspect_log``. The only acceptable
outcomes are a result or a :class:`yawq.errors.YawqError` (see
``tests/fuzz/harness.py``).

Reproducible: hypothesis is derandomized and keeps no example database, so CI
runs the same mutations every time. ``YAWQ_FUZZ_EXAMPLES`` (default 150 per
seed; 60 for ROS 1 MCAP, 75 for a ROS 2 bag, whose every read opens SQLite and builds a
type store: about 30 s of CPU in all) sets the budget; each
test prints its executions and time. Longer runs:
``python tests/fuzz/run_fuzz.py --seconds 120``.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from .conftest import invoke
from .fuzz.harness import INTERESTING, SEEDS, TOKENS, Seed, build_seeds, inputs_for, mutate, oracle

EXAMPLES = int(os.environ.get("YAWQ_FUZZ_EXAMPLES", "150"))
#: ROS 1 messages in MCAP decode ~10x slower (a decoder is generated per read); a ROS 2
#: bag costs ~0.1 s a read
SHARE = {"mcap-ros1": 0.4, "ros2-db3": 0.5, "ros2-metadata": 0.5}

POS = st.floats(0.0, 1.0, exclude_max=True)
OP = st.one_of(
    st.tuples(st.just("flip"), POS, st.integers(0, 7)),
    st.tuples(st.just("byte"), POS, st.integers(0, 255)),
    st.tuples(st.just("int"), POS, st.sampled_from([1, 2, 4, 8]), st.sampled_from(INTERESTING)),
    st.tuples(st.just("truncate"), POS),
    st.tuples(st.just("insert"), POS, st.binary(min_size=1, max_size=64)),
    st.tuples(st.just("delete"), POS, st.integers(1, 256)),
    st.tuples(st.just("splice"), POS, POS, st.integers(1, 512)),
    st.tuples(st.just("dup"), POS, st.integers(1, 512)),
    st.tuples(st.just("token"), POS, st.sampled_from(TOKENS), st.integers(0, 4)),
)


@pytest.fixture(scope="module")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Seed]]:
    base = tmp_path_factory.mktemp("fuzz")
    return base, build_seeds(base)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SEEDS))
def test_mutated_log_gives_a_result_or_a_yawq_error(
    name: str,
    seeds: tuple[Path, dict[str, Seed]],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    base, all_seeds = seeds
    seed = all_seeds[name]
    # the unmutated seed is analysed, with its embedded data and with files
    for embedded in (True, False):
        car, cmap = inputs_for(name, base, embedded, explicit_map=not embedded)
        assert oracle(seed.place(seed.data, tmp_path / "seed"), car, cmap) == "result"
    stats: Counter[str] = Counter()
    budget = max(1, round(EXAMPLES * SHARE.get(name, 1.0)))

    @settings(
        max_examples=budget,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(ops=st.lists(OP, min_size=1, max_size=4), embedded=st.booleans(), explicit=st.booleans())
    def one(ops: list[tuple], embedded: bool, explicit: bool) -> None:
        path = seed.place(mutate(seed.data, ops), tmp_path / "case")
        car, cmap = inputs_for(name, base, embedded, explicit)
        stats["executions"] += 1
        stats[oracle(path, car, cmap)] += 1

    t0 = time.perf_counter()
    one()
    with capsys.disabled():
        print(
            f"\n  fuzz {name}: {stats['executions']} executions ({stats['result']} results, "
            f"{stats['error']} YawqErrors) in {time.perf_counter() - t0:.1f} s",
            end="",
        )
    assert stats["executions"] >= budget


# ---------------------------------------------------------------- regressions

REGRESSIONS = Path(__file__).resolve().parent / "regressions"
#: findings of the fuzzer, kept as their exact (small) bytes: file → expected error
FOUND = {
    # run_fuzz.py --seed 1: a Parquet file whose footer names a column in invalid
    # UTF-8 crashed on table.column_names (UnicodeDecodeError) in analyse and inspect
    "parquet_column_name_not_utf8.parquet": "not a readable Parquet file (a column name is "
    "not UTF-8 text)",
}


@pytest.mark.parametrize("name", sorted(FOUND))
def test_fuzz_finding_is_a_one_line_error(name: str, tmp_path: Path) -> None:
    log = tmp_path / name
    log.write_bytes((REGRESSIONS / name).read_bytes())
    car = tmp_path / "car.toml"
    car.write_text("[vehicle]\nmass = 1300.0\nyaw_inertia = 2000.0\na = 1.2\nb = 1.4\n")
    for args in (["analyse", str(log), "--vehicle", str(car), "--out", str(tmp_path / "o")],
                 ["inspect", str(log)]):  # fmt: skip
        res = invoke(*args)
        assert res.exit_code == 2, res.output
        assert res.stderr == f"yawq: error: {log}: {FOUND[name]}\n"
    assert not (tmp_path / "o").exists()
