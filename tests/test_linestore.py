"""Reference lines kept on disk (sumo_pf.core.linestore): a stored line is the computed
one bit for bit, with its warnings; any change of input, code version or file gives the
computation again, never a wrong line."""

from __future__ import annotations

import math
import os
import warnings

import numpy as np
import pytest

from sumo_pf.core.linestore import ReferenceLineStore
from sumo_pf.core.path import Path
from sumo_pf.core.reference import ReferenceLine, reference_line

from test_reference import KL, R_VEH, _bend
from test_speed_band import _band, _jog

FIELDS = ("s", "x", "y", "psi", "kappa", "dkappa")


def _same(a: ReferenceLine, b: ReferenceLine) -> None:
    for n in FIELDS:
        np.testing.assert_array_equal(getattr(a, n), getattr(b, n))
    assert a.departures == b.departures


def test_a_stored_line_is_the_computed_line_bit_for_bit(tmp_path) -> None:
    store = ReferenceLineStore(tmp_path)
    cases = [(_bend(0.8 * R_VEH, math.pi / 2), {}, None),  # a departure (the window LPs)
             (_jog(0.4, 4.0), {}, _band()),  # the speed band's easing
             (_bend(1.5 * R_VEH, math.pi), {"tolerance": 0.02, "ds": 0.25}, None)]
    for P, opts, band in cases:
        want = reference_line(P, KL, speed_band=band, **opts)
        first = store.reference_line(P, KL, speed_band=band, **opts)
        again = store.reference_line(P, KL, speed_band=band, **opts)
        _same(first, want)
        _same(again, want)
    assert (store.misses, store.hits) == (3, 3)
    assert len(list(tmp_path.glob("*.npz"))) == 3
    assert reference_line(cases[0][0], KL).departures  # (the departure case has one to store)


def test_any_change_of_input_is_a_new_line(tmp_path) -> None:
    store = ReferenceLineStore(tmp_path)
    P = _jog(0.4, 4.0)
    store.reference_line(P, KL, speed_band=_band())
    Q = P.copy()
    Q[2, 1] = np.nextafter(Q[2, 1], 1.0)  # one ulp
    variants = [dict(P=Q, kappa_limit=KL, speed_band=_band()),
                dict(P=P, kappa_limit=np.nextafter(KL, 1.0), speed_band=_band()),
                dict(P=P, kappa_limit=KL, speed_band=_band(margin=0.5)),
                dict(P=P, kappa_limit=KL, speed_band=None),
                dict(P=P, kappa_limit=KL, speed_band=_band(), tolerance=0.02)]
    for kw in variants:
        want = reference_line(**kw)
        _same(store.reference_line(**kw), want)
    assert (store.misses, store.hits) == (6, 0)
    other = ReferenceLineStore(tmp_path)
    other._version = "another version of the code"
    other.reference_line(P, KL, speed_band=_band())
    assert (other.misses, other.hits) == (1, 0)


def test_warnings_are_given_again_on_a_hit(tmp_path) -> None:
    store = ReferenceLineStore(tmp_path)
    P = _bend(0.5 * R_VEH, math.pi / 2, lead=30.0)  # no path within 5 cm keeps the limit
    for _ in range(2):
        with pytest.warns(UserWarning, match="no path within"):
            line = store.reference_line(P, KL, max_departure=0.05)
    assert (store.misses, store.hits) == (1, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _same(line, reference_line(P, KL, max_departure=0.05))


def test_an_error_is_not_stored_and_keeps_its_warnings(tmp_path) -> None:
    store = ReferenceLineStore(tmp_path)
    with pytest.raises(ValueError, match="kappa_limit must be > 0"):
        store.reference_line(_jog(0.4, 4.0), -1.0)
    assert not list(tmp_path.glob("*.npz")) and store.misses == 0


def test_bad_files_are_computed_again(tmp_path) -> None:
    store = ReferenceLineStore(tmp_path)
    A, B = _jog(0.4, 4.0), _jog(0.3, 4.0)
    store.reference_line(A, KL, speed_band=_band())
    store.reference_line(B, KL, speed_band=_band())
    fa, fb = (tmp_path / f"{store.key(P, KL, {}, _band())}.npz" for P in (A, B))
    fb.write_bytes(fa.read_bytes())  # a foreign line under B's name
    _same(store.reference_line(B, KL, speed_band=_band()), reference_line(B, KL, speed_band=_band()))
    fa.write_bytes(fa.read_bytes()[:100])  # a truncated file
    _same(store.reference_line(A, KL, speed_band=_band()), reference_line(A, KL, speed_band=_band()))
    assert (store.misses, store.hits) == (4, 0)
    _same(store.reference_line(A, KL, speed_band=_band()), reference_line(A, KL, speed_band=_band()))
    assert store.hits == 1  # (rewritten)


def test_a_store_that_cannot_be_written_still_gives_the_line(tmp_path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    store = ReferenceLineStore(blocker / "lines")
    P = _jog(0.4, 4.0)
    _same(store.reference_line(P, KL, speed_band=_band()), reference_line(P, KL, speed_band=_band()))
    _same(store.reference_line(P, KL, speed_band=_band()), reference_line(P, KL, speed_band=_band()))
    assert (store.misses, store.hits) == (2, 0)


def test_trim_removes_the_least_recently_used_down_to_three_quarters(tmp_path) -> None:
    store = ReferenceLineStore(tmp_path)
    shapes = [_jog(0.1 * (k + 1), 4.0) for k in range(4)]
    for P in shapes:
        store.reference_line(P, KL, speed_band=_band())
    files = [tmp_path / f"{store.key(P, KL, {}, _band())}.npz" for P in shapes]
    for age, f in enumerate(files):  # the first oldest
        os.utime(f, (1e9 + age, 1e9 + age))
    store.reference_line(shapes[0], KL, speed_band=_band())  # a hit: now the most recent
    sizes = [f.stat().st_size for f in files]
    store.max_bytes = sum(sizes) - 1
    store.trim()
    kept = [f.exists() for f in files]
    # 3/4 of the cap holds at most three of four near-equal files: the two oldest unused go
    assert kept == [True, False, False, True] or kept == [True, False, True, True]
    assert sum(s for s, k in zip(sizes, kept) if k) <= 0.75 * store.max_bytes
    store.max_bytes = 10 ** 9
    store.trim()  # under the cap: nothing removed
    assert [f.exists() for f in files] == kept
    with pytest.raises(ValueError, match="max_bytes must be > 0"):
        ReferenceLineStore(tmp_path, max_bytes=0)


def test_default_directory_follows_the_user_cache(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("SUMO_PF_CACHE_DIR", str(tmp_path))
    store = ReferenceLineStore.default()
    assert store is not None and store.directory == tmp_path / "reference-lines"
    for off in ("off", "", "0", "none"):
        monkeypatch.setenv("SUMO_PF_CACHE_DIR", off)
        assert ReferenceLineStore.default() is None
    monkeypatch.delenv("SUMO_PF_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    store = ReferenceLineStore.default()
    assert store is not None and store.directory == tmp_path / "xdg" / "sumo_pf" / "reference-lines"


def test_a_path_built_through_the_store_is_the_same_path(tmp_path) -> None:
    store = ReferenceLineStore(tmp_path)
    P = _bend(0.8 * R_VEH, math.pi / 2)
    want = Path.from_lanes(P, KL)
    for _ in range(2):
        got = Path.from_lanes(P, KL, store=store)
        for n in FIELDS:
            np.testing.assert_array_equal(getattr(got, n), getattr(want, n))
    assert store.hits == store.misses >= 1
