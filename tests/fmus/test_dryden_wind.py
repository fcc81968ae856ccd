"""DrydenWind: MIL-F-8785C low-altitude Dryden turbulence (paper eq. 12).

The FMU's PRNG cannot be reproduced in Python, so the sequence is tested by its
statistics against the definitions (variance, spectrum, autocorrelation), by
exact identities (same seed, mu = 0, linearity in mu, held samples) and by its
error handling.  Every statistical tolerance comes with the standard error of
the estimate it bounds, computed from the theoretical autocorrelation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from scipy.signal import welch
from support.fmu_harness import LoadedFmu

FT = 0.3048  # [m] per foot
TURBULENCE = ("turbulence_x", "turbulence_y", "turbulence_z")


# ---- independent reference of the definitions ---------------------------------


def mil_f_8785c(
    altitude: float, mu: float = 0.1, wind: float = 10.0, altitude_min: float = 10.0
) -> dict[str, float]:
    """MIL-F-8785C low altitude, written from the standard in feet, returned in SI."""
    h_ft = max(altitude, altitude_min) / FT
    c = 0.177 + 0.000823 * h_ft
    sigma_w = mu * wind
    return {
        "sigma_u": sigma_w / c**0.4,
        "sigma_w": sigma_w,
        "scale_length_u": h_ft / c**1.2 * FT,
        "scale_length_w": h_ft * FT,
    }


def rho_u(lag_norm: np.ndarray) -> np.ndarray:
    """Normalised autocorrelation of u at lag V*tau/L_u: exp(-|x|)."""
    return np.exp(-np.abs(lag_norm))


def rho_vw(lag_norm: np.ndarray) -> np.ndarray:
    """Normalised autocorrelation of v and w at lag V*tau/L: (1 - |x|/2) exp(-|x|)."""
    x = np.abs(lag_norm)
    return (1.0 - 0.5 * x) * np.exp(-x)


def psd_one_sided(
    f: np.ndarray,
    sigma: float,
    scale: float,
    speed: float,
    lateral: bool,
    fs: float,
    n_alias: int = 3000,
) -> np.ndarray:
    """One-sided PSD [(m/s)^2/Hz] of the sequence sampled at fs.

    From the Dryden forms |H_u|^2 = sigma^2 2L/(pi V) / (1 + (L w/V)^2) and
    |H_v|^2 = sigma^2 L/(pi V) (1 + 3 (L w/V)^2) / (1 + (L w/V)^2)^2 (one-sided per
    rad/s): S(f) = 2 pi |H(j 2 pi f)|^2, aliased by sampling,
    S_d(f) = 2 pi sum_m |H(j 2 pi (f + m fs))|^2.  The tail beyond n_alias is
    below 1/(2 n_alias) of the Nyquist level.
    """
    total = np.zeros_like(f)
    for start in range(-n_alias, n_alias + 1, 500):
        m = np.arange(start, min(start + 500, n_alias + 1))
        x = (scale / speed) * 2.0 * np.pi * (f[:, None] + m[None, :] * fs)
        if lateral:
            h2 = sigma**2 * scale / (np.pi * speed) * (1.0 + 3.0 * x**2) / (1.0 + x**2) ** 2
        else:
            h2 = sigma**2 * 2.0 * scale / (np.pi * speed) / (1.0 + x**2)
        total += h2.sum(axis=1)
    return 2.0 * np.pi * total


def variance_rel_std(rho_samples: np.ndarray, n: int) -> float:
    """Relative standard error of the zero-mean variance estimate of a Gaussian sequence.

    Var(s^2)/sigma^4 = (2/n) sum_k rho_k^2 (k over all integers); rho_samples[k] = rho(k).
    """
    return float(np.sqrt(2.0 * (1.0 + 2.0 * np.sum(rho_samples[1:] ** 2)) / n))


def autocorr_std(rho: np.ndarray, k: int, n: int) -> float:
    """Bartlett's standard error of the lag-k sample autocorrelation (rho[m] for m >= 0)."""
    m_max = len(rho) - 1
    m = np.arange(-m_max + k, m_max - k + 1)

    def r(i: np.ndarray) -> np.ndarray:
        return rho[np.abs(i)]

    terms = (
        r(m) ** 2
        + r(m + k) * r(m - k)
        - 4.0 * rho[k] * r(m) * r(m - k)
        + 2.0 * r(m) ** 2 * rho[k] ** 2
    )
    return float(np.sqrt(terms.sum() / n))


def band_tolerance(n_bins: int, n_segments: int) -> float:
    """5 standard errors + 1 % of a band mean of n_bins Welch bins (Hann, 50 % overlap).

    Var = 2.05/(K n): 1.056/K for the overlapping segments (Welch 1967) times 1.94
    for the correlation of neighbouring Hann bins; checked against the scatter of
    16 independent records of 2^20 samples (it matched within 20 %).
    """
    return 5.0 * float(np.sqrt(2.05 / (n_segments * n_bins))) + 0.01


def autocorr(x: np.ndarray, k: int) -> float:
    """Lag-k autocorrelation of a zero-mean sequence (mean known, not removed)."""
    return float(np.dot(x[:-k], x[k:]) / np.dot(x, x)) if k else 1.0


# ---- driving the FMU ---------------------------------------------------------------


def sampled(fmu: LoadedFmu, n: int, h: float, names: tuple[str, ...] = TURBULENCE) -> np.ndarray:
    """n communication steps of h; the outputs after each step, shape (n, len(names))."""
    vrs = [fmu.vr(name) for name in names]
    slave, t0 = fmu.slave, fmu.time
    out = np.empty((n, len(vrs)))
    for i in range(n):
        # t0 + i*h, not a running sum: no drift against the FMU's nanosecond clock
        slave.doStep(currentCommunicationPoint=t0 + i * h, communicationStepSize=h)
        out[i] = slave.getReal(vrs)
    fmu.time = t0 + n * h
    return out


def run(
    path: Path,
    n: int,
    h: float,
    names: tuple[str, ...] = TURBULENCE,
    inputs: dict[str, float] | None = None,
    **parameters: float | int,
) -> np.ndarray:
    with LoadedFmu(path) as fmu:
        fmu.initialize(**parameters)
        if inputs:
            fmu.set(**inputs)
        return sampled(fmu, n, h, names)


@pytest.fixture(scope="module")
def dryden(fmu_paths: dict[str, Path]) -> Path:
    return fmu_paths["DrydenWind"]


# ---- intensities and scale lengths -----------------------------------------------


@pytest.mark.parametrize("altitude", [0.0, 5.0, 10.0, 50.0, 171.0, 304.8, 600.0])
def test_intensities_and_scale_lengths_follow_mil_f_8785c(dryden: Path, altitude: float) -> None:
    with LoadedFmu(dryden) as fmu:
        fmu.initialize(altitude=altitude)
        got = dict(
            zip(
                ("sigma_u", "sigma_w", "scale_length_u", "scale_length_w"),
                fmu.get("sigma_u", "sigma_w", "scale_length_u", "scale_length_w"),
                strict=True,
            )
        )
    ref = mil_f_8785c(altitude)
    for key, value in ref.items():
        assert got[key] == pytest.approx(value, rel=1e-13), key  # same formula: rounding only
    # the paper's metric form (12b): 0.0027 per metre is 0.000823/0.3048 = 0.00270013
    # rounded, which moves sigma_u by < 2e-5 relative up to 600 m
    z = max(altitude, 10.0)
    assert got["sigma_u"] == pytest.approx(1.0 / (0.177 + 0.0027 * z) ** 0.4, rel=3e-5)
    # "Note that zeta_lo >= zeta_ve": below 1000 ft, where 0.177 + 0.000823 h <= 1.
    # Above it the kept low-altitude law gives sigma_u < sigma_w (readme, limits).
    if z <= 1000.0 * FT:
        assert got["sigma_u"] >= got["sigma_w"]
    else:
        assert got["sigma_u"] < got["sigma_w"]


def test_scales_follow_the_altitude_held_at_each_sample_without_feedthrough(
    dryden: Path,
) -> None:
    with LoadedFmu(dryden) as fmu:
        fmu.initialize(altitude=171.0, altitude_min=10.0)
        before = fmu.get("sigma_u", "scale_length_u", *TURBULENCE)
        fmu.set(altitude=40.0)  # no step: the outputs keep the last sample's values
        assert fmu.get("sigma_u", "scale_length_u", *TURBULENCE) == before
        for altitude in np.linspace(40.0, 2.0, 20):  # down through the altitude_min floor
            fmu.set(altitude=float(altitude))
            fmu.step(0.01)  # one sample: evaluated with the altitude held over the step
            sigma_u, sigma_w, l_u, l_w = fmu.get(
                "sigma_u", "sigma_w", "scale_length_u", "scale_length_w"
            )
            ref = mil_f_8785c(float(altitude))
            assert (sigma_u, sigma_w, l_u, l_w) == pytest.approx(
                (ref["sigma_u"], ref["sigma_w"], ref["scale_length_u"], ref["scale_length_w"]),
                rel=1e-13,
            )


def test_outputs_are_held_between_samples(dryden: Path) -> None:
    values = run(dryden, 100, 0.01, noise_sample_time=0.1, seed=3)
    changed = np.flatnonzero(np.any(np.diff(values, axis=0) != 0.0, axis=1)) + 1
    # after step i the time is (i + 1)*0.01: samples at 0.1, 0.2, ... are steps 9, 19, ...
    assert list(changed) == list(range(9, 100, 10))


# ---- variance of each component (eq. 12) over long runs ------------------------------

SEEDS = (1, 2, 3, -7)


@pytest.fixture(scope="module")
def default_runs(dryden: Path) -> np.ndarray:
    """Paper scenario: defaults (W_n = V = 10 m/s, mu = 0.1, z = 171 m, T_s = 0.01 s).

    tau_u = L_u/V = 29.3 s, tau_w = 17.1 s.  Reading every 30 s (3000 samples
    inside each doStep) gives nearly independent values at the cost of the C
    loop only; per seed 6000 reads = 1.8e5 s of turbulence.
    """
    return np.stack([run(dryden, 6000, 30.0, seed=seed) for seed in SEEDS])


def _check_variance(
    x: np.ndarray,
    sigmas: tuple[float, float, float],
    rhos: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> None:
    n = x.shape[0]
    for j, (sigma, rho) in enumerate(zip(sigmas, rhos, strict=True)):
        rel_std = variance_rel_std(rho, n)
        # the 5 % tolerance must be well above the statistical error (here >= 4.5 std)
        assert 5.0 * rel_std < 0.05 / 0.9, (TURBULENCE[j], rel_std)
        ratio = np.mean(x[:, j] ** 2) / sigma**2
        assert abs(ratio - 1.0) < 0.05, (TURBULENCE[j], ratio, rel_std)
        # zero mean: standard error sigma sqrt(sum_k rho_k / n)
        mean_std = sigma * np.sqrt((1.0 + 2.0 * np.sum(rho[1:])) / n)
        assert abs(np.mean(x[:, j])) < 5.0 * mean_std, TURBULENCE[j]


def test_variance_of_each_component_matches_eq12_at_the_paper_defaults(
    default_runs: np.ndarray,
) -> None:
    ref = mil_f_8785c(171.0)
    h = 30.0
    lag = np.arange(200) * h * 10.0  # lag * V [m]
    rhos = (
        rho_u(lag / ref["scale_length_u"]),
        rho_vw(lag / ref["scale_length_u"]),
        rho_vw(lag / ref["scale_length_w"]),
    )
    pooled = default_runs.reshape(-1, 3)  # independent seeds: pooled n = 24000
    _check_variance(pooled, (ref["sigma_u"], ref["sigma_u"], ref["sigma_w"]), rhos)


def test_lag_correlation_at_the_paper_defaults(default_runs: np.ndarray) -> None:
    """At lag 30 s: u decays as exp(-V tau/L_u), v and w as (1 - x/2) exp(-x)."""
    ref = mil_f_8785c(171.0)
    x_u, x_w = 30.0 * 10.0 / ref["scale_length_u"], 30.0 * 10.0 / ref["scale_length_w"]
    lags = np.arange(200)
    for j, rho in enumerate((rho_u(lags * x_u), rho_vw(lags * x_u), rho_vw(lags * x_w))):
        x = default_runs[:, :, j]
        r1 = np.sum(x[:, :-1] * x[:, 1:]) / np.sum(x**2)  # pooled over the seeds
        std = autocorr_std(rho, 1, x.size)
        assert abs(r1 - rho[1]) < 5.0 * std, (TURBULENCE[j], r1, rho[1], std)


def test_components_and_seeds_are_uncorrelated(default_runs: np.ndarray) -> None:
    """Sample correlation of independent sequences: standard error sqrt(sum rho1 rho2 / n)."""
    ref = mil_f_8785c(171.0)
    lags = np.arange(-200, 201) * 300.0  # V*h*k [m]
    rho = {
        0: rho_u(lags / ref["scale_length_u"]),
        1: rho_vw(lags / ref["scale_length_u"]),
        2: rho_vw(lags / ref["scale_length_w"]),
    }
    n = default_runs.shape[1]

    def corr(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.dot(a, b) / np.sqrt(np.dot(a, a) * np.dot(b, b)))

    for s1 in range(len(SEEDS)):
        for j1 in range(3):
            for s2 in range(s1, len(SEEDS)):
                for j2 in range(3):
                    if (s2, j2) <= (s1, j1):
                        continue
                    std = np.sqrt(np.sum(rho[j1] * rho[j2]) / n)
                    r = corr(default_runs[s1, :, j1], default_runs[s2, :, j2])
                    # 5 std: the 66 pairs stay below a 1e-4 false-alarm chance
                    assert abs(r) < 5.0 * std, (SEEDS[s1], j1, SEEDS[s2], j2, r, std)


def test_initial_state_is_drawn_from_the_stationary_distribution(dryden: Path) -> None:
    """Across 4000 seeds the outputs at t = 0 (no step) have the variance sigma^2.

    Independent seeds: relative standard error sqrt(2/4000) = 2.2 %, so 12 % is > 5
    std, while starting from rest (0), or with P = I/2 instead of I/4 for v and w
    (variance x2), cannot pass.
    """
    n = 4000
    x = np.empty((n, 3))
    with LoadedFmu(dryden) as fmu:
        vrs = [fmu.vr(name) for name in TURBULENCE]
        for i in range(n):
            fmu.slave.reset()
            fmu.initialize(seed=1000 + i)
            x[i] = fmu.slave.getReal(vrs)
    ref = mil_f_8785c(171.0)
    for j, sigma in enumerate((ref["sigma_u"], ref["sigma_u"], ref["sigma_w"])):
        assert np.mean(x[:, j] ** 2) / sigma**2 == pytest.approx(1.0, abs=0.12), TURBULENCE[j]
        assert abs(np.mean(x[:, j])) < 5.0 * sigma / np.sqrt(n), TURBULENCE[j]


def test_variance_with_one_second_samples_at_the_altitude_floor(dryden: Path) -> None:
    """T_s = 1 s at z = altitude_min = 10 m: T' = 0.15 (u, v) and 1.0 (w) per sample.

    The discretisation is exact for any T', so the variance must not depend on T_s.
    Every sample is read; n = 2 x 75000 samples (seeds 11, 12).
    """
    ref = mil_f_8785c(10.0)
    x = np.concatenate(
        [run(dryden, 75000, 1.0, altitude=10.0, noise_sample_time=1.0, seed=s) for s in (11, 12)]
    )
    lag = np.arange(400) * 10.0
    rhos = (
        rho_u(lag / ref["scale_length_u"]),
        rho_vw(lag / ref["scale_length_u"]),
        rho_vw(lag / ref["scale_length_w"]),
    )
    _check_variance(x, (ref["sigma_u"], ref["sigma_u"], ref["sigma_w"]), rhos)


# ---- spectrum and autocorrelation of the sampled sequence ---------------------------

FAST = {"altitude": 10.0, "airspeed_source": 1, "noise_sample_time": 0.01, "seed": 21}
FAST_SPEED = 50.0  # [m/s]: tau_u = 67.3/50 = 1.35 s, tau_w = 10/50 = 0.2 s
N_FAST = 2**19  # 5243 s = 3900 tau_u


@pytest.fixture(scope="module")
def fast_run(dryden: Path) -> np.ndarray:
    """Every 0.01 s sample of a run with V = airspeed input = 50 m/s at z = 10 m."""
    return run(dryden, N_FAST, 0.01, inputs={"airspeed": FAST_SPEED}, **FAST)


def test_spectrum_follows_the_dryden_forms_with_the_corner_at_v_over_l(
    fast_run: np.ndarray,
) -> None:
    fs = 100.0
    nperseg = 2**13  # 82 s = 61 tau_u: resolution 0.012 Hz, u's corner V/(2 pi L_u) = 0.12 Hz
    ref = mil_f_8785c(10.0)
    for j, (sigma, scale, lateral) in enumerate(
        (
            (ref["sigma_u"], ref["scale_length_u"], False),
            (ref["sigma_u"], ref["scale_length_u"], True),
            (ref["sigma_w"], ref["scale_length_w"], True),
        )
    ):
        # the process has zero mean: no detrending (it would bias the lowest bins)
        f, p = welch(
            fast_run[:, j],
            fs=fs,
            window="hann",
            nperseg=nperseg,
            noverlap=nperseg // 2,
            detrend=False,
        )
        n_segments = 2 * N_FAST // nperseg - 1
        keep = (f >= 3 * f[1]) & (f <= 0.9 * fs / 2)
        f, p = f[keep], p[keep]
        expected = psd_one_sided(f, sigma, scale, FAST_SPEED, lateral, fs)
        # 16 log-spaced bands, merged until each holds >= 20 bins; in each band the
        # mean of measured/expected must be 1 within 5 standard errors plus 1 % for
        # the Hann window's smoothing and the truncated alias sum (both < 0.5 %).
        edges = np.geomspace(f[0], f[-1] * (1 + 1e-9), 17)
        band = np.clip(np.searchsorted(edges, f, side="right") - 1, 0, 15)
        start = 0
        while start < len(f):
            stop = start
            while stop < len(f) and (stop - start < 20 or band[stop] == band[stop - 1]):
                stop += 1
            ratio = np.mean(p[start:stop] / expected[start:stop])
            tolerance = band_tolerance(stop - start, n_segments)
            assert abs(ratio - 1.0) < tolerance, (TURBULENCE[j], f[start], ratio, tolerance)
            start = stop
        # and around the corner f_c = V/(2 pi L) itself.  A scale length off by 2
        # (MIL-HDBK-1797's L_w = h/2) moves this ratio by -33 % for w; the plateau
        # below the corner (the first bands) halves.
        f_c = FAST_SPEED / (2.0 * np.pi * scale)
        near = (f > 0.5 * f_c) & (f < 2.0 * f_c)
        ratio = np.mean(p[near] / expected[near])
        assert abs(ratio - 1.0) < band_tolerance(int(near.sum()), n_segments), TURBULENCE[j]


def test_autocorrelation_decays_as_the_dryden_forms(fast_run: np.ndarray) -> None:
    """u: exp(-V tau/L_u); w: (1 - V tau/(2 L_w)) exp(-V tau/L_w), incl. its negative lobe."""
    ref = mil_f_8785c(10.0)
    t_norm_u = 0.01 * FAST_SPEED / ref["scale_length_u"]
    t_norm_w = 0.01 * FAST_SPEED / ref["scale_length_w"]
    m = np.arange(4000)
    cases = (
        (0, rho_u(m * t_norm_u), ref["scale_length_u"]),
        (2, rho_vw(m * t_norm_w), ref["scale_length_w"]),
    )
    for j, rho, scale in cases:
        tau = scale / FAST_SPEED
        for multiple in (0.25, 0.5, 1.0, 2.0, 3.0):
            k = int(round(multiple * tau / 0.01))
            r = autocorr(fast_run[:, j], k)
            std = autocorr_std(rho, k, N_FAST)
            assert abs(r - rho[k]) < 5.0 * std, (TURBULENCE[j], multiple, r, rho[k], std)
            assert std < 0.02  # the check is sharp: errors of 0.1 in rho cannot pass


# ---- exact identities --------------------------------------------------------------


def test_same_seed_is_bit_identical_whatever_the_communication_step(dryden: Path) -> None:
    names = (*TURBULENCE, "wind_x", "turbulence_norm")
    a = run(dryden, 2000, 0.01, names, seed=42)
    b = run(dryden, 2000, 0.01, names, seed=42)
    assert np.array_equal(a, b)
    # samples sit on the absolute grid k*T_s: reading every 5th gives the same numbers
    c = run(dryden, 400, 0.05, names, seed=42)
    assert np.array_equal(c, a[4::5])
    d = run(dryden, 2000, 0.01, names, seed=43)
    assert not np.any(d[:, :3] == a[:, :3])


def test_turbulence_scales_exactly_with_mu_for_one_seed(dryden: Path) -> None:
    """With V = W_n the normalised gusts of a seed are independent of mu (and of the
    kite's trajectory): doubling mu doubles every sample exactly."""
    a = run(dryden, 500, 0.01, intensity_factor=0.1, seed=5)
    b = run(dryden, 500, 0.01, intensity_factor=0.2, seed=5)
    assert np.array_equal(b, 2.0 * a)  # mu*W_n = 1 and 2 exactly: sigma doubles exactly


def test_nominal_airspeed_source_ignores_the_airspeed_input(dryden: Path) -> None:
    a = run(dryden, 500, 0.01, seed=8)
    b = run(dryden, 500, 0.01, inputs={"airspeed": -3.0}, seed=8)  # unused: no error
    assert np.array_equal(a, b)
    c = run(dryden, 500, 0.01, inputs={"airspeed": 35.0}, seed=8, airspeed_source=1)
    assert not np.array_equal(a, c)


def test_zero_intensity_gives_exactly_the_nominal_wind(dryden: Path) -> None:
    names = ("wind_x", "wind_y", "wind_z", *TURBULENCE, "turbulence_norm", "sigma_u", "sigma_w")
    x = run(dryden, 300, 0.01, names, intensity_factor=0.0, wind_nominal=12.5)
    expected = np.zeros(len(names))
    expected[0] = 12.5
    assert np.array_equal(x, np.tile(expected, (300, 1)))


def test_wind_is_nominal_plus_turbulence(dryden: Path) -> None:
    names = ("wind_x", "wind_y", "wind_z", *TURBULENCE, "turbulence_norm")
    x = run(dryden, 200, 0.01, names, wind_nominal=7.0, intensity_factor=0.15, seed=9)
    np.testing.assert_array_equal(x[:, 0], 7.0 + x[:, 3])
    np.testing.assert_array_equal(x[:, 1:3], x[:, 4:6])
    np.testing.assert_allclose(x[:, 6], np.linalg.norm(x[:, 3:6], axis=1), rtol=1e-15)


# ---- errors --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("wind_nominal", -1.0),
        ("intensity_factor", -0.1),
        ("noise_sample_time", 1e-5),
        ("noise_sample_time", 200.0),
        ("noise_sample_time", 0.0),
        ("airspeed_source", 2),
        ("airspeed_source", -1),
        ("altitude_min", 0.0),
        ("altitude_min", -5.0),
        ("wind_nominal", float("inf")),
    ],
)
def test_bad_parameters_are_rejected_and_named(dryden: Path, name: str, value: float) -> None:
    with LoadedFmu(dryden) as fmu:
        with pytest.raises(FMICallException, match="status 3"):
            fmu.set(**{name: value})
        assert f"{name} = " in fmu.errors()


def test_negative_altitude_is_an_error_at_the_sample_that_uses_it(dryden: Path) -> None:
    with LoadedFmu(dryden) as fmu:
        fmu.initialize()
        fmu.step(0.01)
        fmu.set(altitude=-5.0)  # accepted at set: it is an input
        fmu.step(0.004)  # no sample instant in (0.01, 0.014]: the value is not used
        with pytest.raises(FMICallException, match="status 3"):
            fmu.step(0.01)
        assert "altitude = -5 m" in fmu.errors()
    with LoadedFmu(dryden) as fmu:
        fmu.set(altitude=-1.0)
        with pytest.raises(FMICallException, match="status 3"):
            fmu.initialize()  # the initial scales need the altitude
        assert "altitude = -1 m" in fmu.errors()


@pytest.mark.parametrize("airspeed", [0.0, -4.0])
def test_non_positive_airspeed_is_an_error_when_used(dryden: Path, airspeed: float) -> None:
    with LoadedFmu(dryden) as fmu:
        fmu.initialize(airspeed_source=1)
        fmu.set(airspeed=airspeed)
        with pytest.raises(FMICallException, match="status 3"):
            fmu.step(0.01)
        assert f"airspeed = {airspeed:g} m/s must be > 0 with airspeed_source = 1" in fmu.errors()


def test_filters_at_rest_start_from_zero_and_meet_the_stationary_run(dryden: Path) -> None:
    """initial_state = 1 starts the filters at zero with the same innovations: u differs
    from the stationary run by exactly u_stationary(0)·exp(−t·V/L_u) (first-order filter
    at a constant altitude), so the gusts build up over L/V instead of being there at t = 0."""
    common = dict(intensity_factor=0.1, seed=11)
    n, h = 3000, 0.01
    stationary = run(dryden, n, h, ("turbulence_x", "scale_length_u"), **common)
    at_rest = run(dryden, n, h, ("turbulence_x",), initial_state=1, **common)
    with LoadedFmu(dryden) as fmu:
        fmu.initialize(initial_state=1, **common)
        assert fmu.get("turbulence_x", "turbulence_y", "turbulence_z") == [0.0, 0.0, 0.0]
    with LoadedFmu(dryden) as fmu:
        fmu.initialize(**common)
        (u0,) = fmu.get("turbulence_x")
    length = stationary[0, 1]
    t = h * np.arange(1, n + 1)
    expected = u0 * np.exp(-t * 10.0 / length)  # V = W_n = 10 m/s (airspeed_source 0)
    # rounding of the two recursions only: 1e-12 of the turbulence scale
    np.testing.assert_allclose(stationary[:, 0] - at_rest[:, 0], expected, atol=1e-12)
