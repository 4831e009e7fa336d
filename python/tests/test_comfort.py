"""awz and friends: against ISO 2631-1's own Wk table, and against the CLI's
`awz --signal` on the same samples."""

import numpy as np
import pytest

import crossride

FS_HZ = 1000.0

# ISO 2631-1:1997 Table 3, Wk (the principal weighting for z on the seat),
# at the nominal one-third-octave frequencies: Hz -> weight
ISO_WK = {1.0: 0.482, 2.0: 0.531, 4.0: 0.967, 5.0: 1.039, 6.3: 1.054, 8.0: 1.036, 10.0: 0.988,
          16.0: 0.768, 20.0: 0.636}


def sine(f_hz: float, amp_mps2: float = 1.0, secs: float = 20.0) -> np.ndarray:
    t = np.arange(int(secs * FS_HZ)) / FS_HZ
    return amp_mps2 * np.sin(2 * np.pi * f_hz * t)


@pytest.mark.parametrize("f_hz", sorted(ISO_WK))
@pytest.mark.parametrize("method", ["fft", "iir"])
def test_awz_of_a_sine_is_the_standards_weight(f_hz, method):
    # after 5 s of lead-in the start-up transient has died out
    a = crossride.awz(sine(f_hz, 2.0), FS_HZ, method=method, from_s=5.0)
    want = ISO_WK[f_hz] * 2.0 / np.sqrt(2.0)
    # the table gives three figures
    assert a == pytest.approx(want, rel=0.005 if method == "fft" else 0.01), (f_hz, a / want)


def test_figures_are_the_clis_on_the_same_signal(cli, tmp_path):
    rng = np.random.default_rng(2631)
    x = rng.normal(0.0, 0.8, 30_000) + 1.5 * np.sin(2 * np.pi * 4.0 * np.arange(30_000) / FS_HZ)
    f = tmp_path / "signal.csv"
    f.write_text("".join(f"{float(v)!r}\n" for v in x))  # repr: the same f64 back
    for method in ("iir", "fft", "bands"):
        want = cli.json("awz", "--signal", f, "--rate-hz", "1000", "--method", method,
                        "--from-s", "2", "--to-s", "25", "--json")
        got = crossride.evaluate(x, FS_HZ, method=method, from_s=2.0, to_s=25.0)
        for k in ("a_w", "vdv", "mtvv", "mtvv_exp", "peak", "crest_factor", "comfort", "comfort_iso", "from_s", "to_s"):
            assert got[k] == want[k], (method, k)
        assert crossride.awz(x, FS_HZ, method=method, from_s=2.0, to_s=25.0) == want["a_w"]
        assert crossride.vdv(x, FS_HZ, method=method, from_s=2.0, to_s=25.0) == want["vdv"]
        assert crossride.mtvv(x, FS_HZ, method=method, from_s=2.0, to_s=25.0) == want["mtvv"]
        assert crossride.crest_factor(x, FS_HZ, method=method, from_s=2.0, to_s=25.0) == want["crest_factor"]


def test_weigh_returns_the_weighted_record():
    x = sine(5.0)
    y = crossride.weigh(x, FS_HZ)
    assert y.shape == x.shape and y.dtype == np.float64
    # its r.m.s. after the lead-in is the a_w over the same window
    assert np.sqrt(np.mean(y[5000:] ** 2)) == pytest.approx(crossride.awz(x, FS_HZ, from_s=5.0), rel=1e-9)
    # any array-like of numbers is taken (a list, float32)
    assert crossride.awz(list(x), FS_HZ) == crossride.awz(x, FS_HZ)


def test_a_100_hz_record_is_weighted_up_to_nyquist():
    fs = 100.0
    t = np.arange(6000) / fs
    ev = crossride.evaluate(np.sin(2 * np.pi * 5.0 * t), fs)
    assert ev["bandwidth_limited_hz"] == 50.0
    # 5 Hz is far below Nyquist: still the table's weight
    assert ev["a_w"] == pytest.approx(1.039 / np.sqrt(2), rel=0.01)


def test_comfort_classes_of_the_standard():
    # ISO 2631-1 Annex C ranges, overlapping; the paper's crisp classes split
    # the overlaps at their midpoints (0.565, 0.9, ...)
    assert crossride.iso_reactions(0.2) == ["not uncomfortable"]
    assert crossride.iso_reactions(0.55) == ["a little uncomfortable", "fairly uncomfortable"]
    assert crossride.iso_reactions(2.2) == ["very uncomfortable", "extremely uncomfortable"]
    assert crossride.comfort_class(0.3) == "not_uncomfortable"
    assert crossride.comfort_class(0.55) == "a_little_uncomfortable"
    assert crossride.comfort_class(0.6) == "fairly_uncomfortable"
    assert crossride.comfort_class(3.0) == "extremely_uncomfortable"
    assert crossride.comfort_class(float("nan")) is None
