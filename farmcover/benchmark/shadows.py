"""Shadow model against measured data: the ``wind`` cloud model beside a real 1 Hz pyranometer array.

Data: HOPE-Melpitz (Macke et al. 2017, *ACP* 17, 4887, doi:10.5194/acp-17-4887-2017), 50 pyranometers in a
~2 × 2 km array at Melpitz, Germany, global horizontal irradiance (GHI) at 1 Hz for 2013-09-08
09:15–10:15 UTC, as redistributed by solarspatialtools (``demos/data/hope_melpitz_1s.h5``). The file is read
from ``../shared/data/cloud/`` at run time and never copied into the repository.

Method (see docs/shadows.md):

1. Solar zenith from the Astronomical Almanac's low-precision solar coordinates (USNO "Approximate Solar
   Coordinates", about 0.01°); clear-sky GHI from the Haurwitz (1945) model
   ``GHI_clear = 1098 · cos z · exp(−0.059 / cos z)`` W/m².
2. The array reads about 1.47 × Haurwitz in direct sun — above the top-of-atmosphere horizontal irradiance
   (840–910 W/m² for this hour) — so the clear-sky curve is scaled by one factor fitted to the data: the
   mode of ``GHI / GHI_clear`` above 1 (the level the sensors read in direct sun).
   ``k = GHI / (scale · GHI_clear)``.
3. A second is shaded where ``k < threshold`` (0.6; sensitivity at 0.5 and 0.7, and without the scale).
   Shadow durations are the run lengths of shaded seconds at each sensor, gaps the run lengths of sunlit
   seconds; runs touching the first or last second of the hour are censored and left out.
4. The ``wind`` model runs on a field the size of the array with ``cell_size_m = 19.67 m`` and
   ``fleet.speed_mps = 19.67`` (one step = one second), wind 19.67 m/s, ``shadow_fraction`` set to the
   measured fraction, wind direction from the array's own cloud-motion fit (:func:`cloud_motion`); the
   shadow state of the cells under the 50 sensors is recorded for 3601 samples (reset + 3600 steps) over
   several seeds and treated exactly like the measurement.
5. Durations are compared with a two-sample Kolmogorov–Smirnov statistic (``scipy.stats.ks_2samp``). Runs are
   not independent samples (neighbouring sensors see the same cloud), so the p-value is optimistic and
   only the statistic is used to rank models. A small grid search over ``radius_m`` (and ``aspect``)
   finds the values that fit this hour best; two independent populations OR-ed together
   (:func:`simulate_mixture`) show what a heavier-tailed size law would give.
"""

from __future__ import annotations

import json
import os
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from farmcover.atomic import atomic_open, atomic_path
from farmcover.errors import FarmcoverError

#: cloud (shadow) speed for the hour, m/s (solarspatialtools ``synthetic_clouds_demo``,
#: Jamaly & Kleissl 2018 cloud-motion vectors)
CLOUD_SPEED_MPS = 19.67
#: clear-sky index below which a second counts as shaded
DEFAULT_THRESHOLD = 0.6
#: thresholds reported in the sensitivity table
SENSITIVITY_THRESHOLDS = (0.5, 0.6, 0.7)
#: the data file, relative to ``../shared/data``
DATA_RELPATH = Path("cloud") / "hope_melpitz_1s.h5"
#: seeds of the simulated hours
DEFAULT_SEEDS = tuple(range(8))
#: cells of margin around the sensor array in the simulated field
MARGIN_CELLS = 2
#: ``radius_m`` ranges tried by the grid search (metres, semi-major axis)
RADIUS_GRID: tuple[tuple[float, float], ...] = tuple(
    (lo, hi)
    for lo in (10.0, 25.0, 50.0, 100.0)
    for hi in (100.0, 150.0, 250.0, 500.0, 1000.0, 1500.0)
    if lo < hi
)
#: ``aspect`` ranges tried with the best radius range
ASPECT_GRID: tuple[tuple[float, float], ...] = ((0.5, 1.0), (0.2, 1.0), (0.8, 1.0))
#: two independent cloud populations (small, large) OR-ed together: a heavier-tailed size mix than one
#: uniform radius range; ``share`` is the large population's part of ``−ln(1 − shadow_fraction)``
MIXTURE_SMALL_M = (25.0, 250.0)
MIXTURE_LARGE_M = (300.0, 1500.0)
MIXTURE_SHARES = (0.25, 0.5, 0.75)

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


# ------------------------------------------------------------------------------------------- data


@dataclass(frozen=True)
class IrradianceSeries:
    """GHI of a sensor array.

    Attributes:
        times: ``datetime64[s]`` UTC, one per row.
        ghi: ``float64[T, N]`` global horizontal irradiance, W/m².
        sensor_ids: ``int64[N]`` the campaign's sensor numbers.
        lat_deg, lon_deg: ``float64[N]`` WGS84 positions.
        east_m, north_m: ``float64[N]`` UTM coordinates (zone ``utm_zone``).
    """

    times: NDArray[np.datetime64]
    ghi: FloatArray
    sensor_ids: IntArray
    lat_deg: FloatArray
    lon_deg: FloatArray
    east_m: FloatArray
    north_m: FloatArray
    utm_zone: int

    @property
    def n_sensors(self) -> int:
        return int(self.ghi.shape[1])

    def subset(self, sensors: Sequence[int] | slice) -> IrradianceSeries:
        """The same series for some sensors only (column indices)."""
        idx = np.arange(self.n_sensors)[sensors] if isinstance(sensors, slice) else np.asarray(sensors)
        return IrradianceSeries(
            self.times,
            self.ghi[:, idx],
            self.sensor_ids[idx],
            self.lat_deg[idx],
            self.lon_deg[idx],
            self.east_m[idx],
            self.north_m[idx],
            self.utm_zone,
        )


def default_data_path() -> Path:
    """``../shared/data/cloud/hope_melpitz_1s.h5`` beside the source tree.

    The environment variable ``FARMCOVER_SHARED_DATA`` replaces ``../shared/data``.
    """
    env = os.environ.get("FARMCOVER_SHARED_DATA")
    base = Path(env) if env else Path(__file__).resolve().parents[3] / "shared" / "data"
    return base / DATA_RELPATH


def load_melpitz(path: str | Path | None = None) -> IrradianceSeries:
    """Read the HOPE-Melpitz 1 Hz file (PyTables tables read with h5py; pandas is not needed).

    Raises:
        FarmcoverError: the file is missing or does not hold the expected tables.
    """
    import h5py

    p = Path(path) if path is not None else default_data_path()
    if not p.is_file():
        raise FarmcoverError(
            f"{p}: HOPE-Melpitz irradiance file not found (expected ../shared/data/{DATA_RELPATH.as_posix()})"
        )
    try:
        with h5py.File(p, "r") as f:
            table = f["/data/table"]
            rows = table[:]
            kind = table.attrs["values_block_0_kind"]
            latlon = f["/latlon/table"][:]
            utm = f["/utm/table"][:]
    except (OSError, KeyError) as exc:
        raise FarmcoverError(f"{p}: not a HOPE-Melpitz table file ({exc})") from None
    # the column labels are a protocol-0 pickled list of ints ("I2\naI7\n..."): read them without unpickling
    ids = np.array([int(m) for m in re.findall(rb"I(\d+)", bytes(kind))], dtype=np.int64)
    ghi = np.asarray(rows["values_block_0"], dtype=np.float64)
    if ids.size != ghi.shape[1]:
        raise FarmcoverError(f"{p}: {ghi.shape[1]} GHI columns but {ids.size} sensor labels")
    pos_ids = np.asarray(latlon["index"], dtype=np.int64)
    order = np.searchsorted(pos_ids, ids)
    if not np.array_equal(pos_ids[np.clip(order, 0, pos_ids.size - 1)], ids):
        raise FarmcoverError(f"{p}: sensor labels of /data and /latlon disagree")
    ll = np.asarray(latlon["values_block_0"], dtype=np.float64)[order]
    en = np.asarray(utm["values_block_0"], dtype=np.float64)[order]
    times = np.asarray(rows["index"], dtype="datetime64[ns]").astype("datetime64[s]")
    return IrradianceSeries(
        times=times,
        ghi=ghi,
        sensor_ids=ids,
        lat_deg=ll[:, 0],
        lon_deg=ll[:, 1],
        east_m=en[:, 0],
        north_m=en[:, 1],
        utm_zone=int(en[0, 2]),
    )


# ------------------------------------------------------------------------------------- clear sky


def solar_zenith_deg(times: NDArray[np.datetime64], lat_deg: float, lon_deg: float) -> FloatArray:
    """Solar zenith angle in degrees from the Astronomical Almanac's low-precision solar coordinates.

    The algorithm of the U.S. Naval Observatory's "Approximate Solar Coordinates" (also the basis of
    Michalsky 1988): mean longitude and anomaly of the Sun from days since J2000.0, ecliptic longitude,
    obliquity, right ascension and declination, and the hour angle from Greenwich mean sidereal time. About
    0.01° in 1950–2050, far below what a 1 s irradiance threshold needs. (The Spencer 1971 Fourier series is
    simpler but off by up to ~0.5° in declination near the equinoxes, a day's phase of the leap cycle.)
    ``times`` are UTC; refraction is ignored.
    """
    t = np.asarray(times, dtype="datetime64[s]")
    n = (t - np.datetime64("2000-01-01T12:00:00", "s")).astype(np.int64) / 86400.0  # days since J2000.0
    mean_lon = np.radians((280.460 + 0.9856474 * n) % 360.0)
    anomaly = np.radians((357.528 + 0.9856003 * n) % 360.0)
    ecl_lon = mean_lon + np.radians(1.915) * np.sin(anomaly) + np.radians(0.020) * np.sin(2 * anomaly)
    obliquity = np.radians(23.439 - 0.0000004 * n)
    right_asc = np.arctan2(np.cos(obliquity) * np.sin(ecl_lon), np.cos(ecl_lon))
    decl = np.arcsin(np.sin(obliquity) * np.sin(ecl_lon))
    gmst_h = (18.697374558 + 24.06570982441908 * n) % 24.0
    hour_angle = np.radians(gmst_h * 15.0 + lon_deg) - right_asc
    phi = np.radians(lat_deg)
    cos_z = np.sin(phi) * np.sin(decl) + np.cos(phi) * np.cos(decl) * np.cos(hour_angle)
    return np.asarray(np.degrees(np.arccos(np.clip(cos_z, -1.0, 1.0))), dtype=np.float64)


def haurwitz_ghi(zenith_deg: Any) -> FloatArray:
    """Haurwitz (1945) clear-sky GHI in W/m²: ``1098 · cos z · exp(−0.059 / cos z)``, 0 with the sun down."""
    cz = np.cos(np.radians(np.asarray(zenith_deg, dtype=np.float64)))
    out = np.zeros_like(cz)
    up = cz > 0.0
    out[up] = 1098.0 * cz[up] * np.exp(-0.059 / cz[up])
    return out


def fit_clear_sky_scale(ratio: Any, lo: float = 1.0, hi: float = 2.5, bin_width: float = 0.01) -> float:
    """The level an array reads in direct sun: the mode of ``GHI / GHI_clear`` between ``lo`` and ``hi``.

    Histogram of the pooled ratios in ``bin_width`` bins, smoothed over 5 bins; the centre of the fullest bin.
    Returns 1.0 when no ratio lies in the range (the clear-sky model is then taken as it is).
    """
    r = np.asarray(ratio, dtype=np.float64).ravel()
    r = r[(r >= lo) & (r < hi)]
    if r.size == 0:
        return 1.0
    edges = np.arange(lo, hi + bin_width, bin_width)
    counts, edges = np.histogram(r, bins=edges)
    smooth = np.convolve(counts.astype(np.float64), np.ones(5) / 5.0, mode="same")
    i = int(np.argmax(smooth))
    return float(0.5 * (edges[i] + edges[i + 1]))


@dataclass(frozen=True)
class ClearSkyIndex:
    """Clear-sky index of a series: ``k = GHI / (scale · GHI_clear)``."""

    k: FloatArray
    ghi_clear: FloatArray
    zenith_deg: FloatArray
    scale: float


def clear_sky_index(series: IrradianceSeries, *, calibrate: bool = True) -> ClearSkyIndex:
    """Clear-sky index per sample: Haurwitz at the array's mean position, scaled to the data if asked."""
    zen = solar_zenith_deg(series.times, float(series.lat_deg.mean()), float(series.lon_deg.mean()))
    clear = haurwitz_ghi(zen)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(clear[:, None] > 0, series.ghi / clear[:, None], np.nan)
    scale = fit_clear_sky_scale(ratio[np.isfinite(ratio)]) if calibrate else 1.0
    return ClearSkyIndex(k=ratio / scale, ghi_clear=clear, zenith_deg=zen, scale=scale)


# ------------------------------------------------------------------------------------ run lengths


def run_lengths(mask: Any, *, value: bool = True, drop_censored: bool = True) -> IntArray:
    """Lengths of the runs of ``value`` in ``mask`` along axis 0 (each column separately), column by column.

    A 1-D mask is one column. Runs that touch the first or the last sample are censored (their true length is
    unknown) and left out unless ``drop_censored`` is False.

    >>> run_lengths([0, 1, 1, 0, 1, 0, 0, 1, 1, 1, 0]).tolist()
    [2, 1, 3]
    >>> run_lengths([1, 1, 0, 1, 0, 1]).tolist()
    [1]
    >>> run_lengths([1, 1, 0, 1, 0, 1], drop_censored=False).tolist()
    [2, 1, 1]
    """
    m = np.asarray(mask).astype(bool)
    if m.ndim == 1:
        m = m[:, None]
    if m.ndim != 2:
        raise ValueError(f"mask must be 1-D or 2-D, got shape {m.shape}")
    if not value:
        m = ~m
    n = m.shape[0]
    pad = np.zeros((1, m.shape[1]), dtype=np.int8)
    d = np.diff(np.concatenate([pad, m.astype(np.int8), pad], axis=0), axis=0).T  # [cols, n+1]
    _, starts = np.nonzero(d == 1)
    _, ends = np.nonzero(d == -1)  # same count and column order as starts
    lengths = (ends - starts).astype(np.int64)
    if drop_censored:
        lengths = lengths[(starts > 0) & (ends < n)]
    return lengths


@dataclass(frozen=True)
class ShadowStats:
    """Shadow statistics of point series: fraction of time shaded, shadow durations and gaps (seconds)."""

    fraction_per_point: FloatArray
    durations_s: IntArray
    gaps_s: IntArray
    #: length of each point's record in seconds
    seconds: int = 0

    @property
    def fraction(self) -> float:
        return float(self.fraction_per_point.mean())

    def summary(self) -> dict[str, Any]:
        def q(a: IntArray) -> dict[str, float]:
            if a.size == 0:
                return {"n": 0}
            p = np.percentile(a, [10, 50, 90])
            return {
                "n": int(a.size),
                "mean": round(float(a.mean()), 2),
                "p10": float(p[0]),
                "median": float(p[1]),
                "p90": float(p[2]),
                "max": int(a.max()),
            }

        hours = self.seconds / 3600.0 if self.seconds else float("nan")
        return {
            "fraction_shaded": round(self.fraction, 4),
            "shadows_per_point_hour": round(
                self.durations_s.size / (self.fraction_per_point.size * hours), 2
            ),
            "fraction_min": round(float(self.fraction_per_point.min()), 4),
            "fraction_max": round(float(self.fraction_per_point.max()), 4),
            "durations_s": q(self.durations_s),
            "gaps_s": q(self.gaps_s),
        }


def shadow_statistics(shaded: Any) -> ShadowStats:
    """Statistics of a ``bool[T, points]`` (or ``bool[T]``) shadow record at 1 s per sample."""
    m = np.asarray(shaded).astype(bool)
    if m.ndim == 1:
        m = m[:, None]
    return ShadowStats(
        fraction_per_point=m.mean(axis=0).astype(np.float64),
        durations_s=run_lengths(m, value=True),
        gaps_s=run_lengths(m, value=False),
        seconds=int(m.shape[0]),
    )


def measured_shadows(
    series: IrradianceSeries, threshold: float = DEFAULT_THRESHOLD, *, calibrate: bool = True
) -> tuple[BoolArray, ClearSkyIndex]:
    """The ``bool[T, N]`` shaded mask ``k < threshold`` of a series and its clear-sky index."""
    csi = clear_sky_index(series, calibrate=calibrate)
    return np.asarray(csi.k < threshold), csi


# ---------------------------------------------------------------------------------- cloud motion


@dataclass(frozen=True)
class CloudMotion:
    """Cloud (shadow) motion estimated from the array: speed and the direction it comes FROM."""

    speed_mps: float
    from_deg: float
    pairs: int


def cloud_motion(
    k: Any, east_m: Any, north_m: Any, *, max_lag_s: int = 200, min_peak: float = 0.5
) -> CloudMotion:
    """Frozen-field cloud-motion vector from the lags of peak cross-correlation between sensor pairs.

    For a shadow pattern moving rigidly with velocity ``v``, sensor ``j`` sees sensor ``i``'s signal
    ``Δr·v/|v|²`` seconds later. The lag of the peak cross-correlation of the first differences of ``k`` is
    found for every pair (FFT, ``±max_lag_s``); pairs whose normalised peak exceeds ``min_peak`` give a least
    squares fit of the slowness vector ``s = v/|v|²`` (in the spirit of Bosch, Zheng & Kleissl 2013).
    """
    x = np.diff(np.asarray(k, dtype=np.float64), axis=0)
    x = (x - x.mean(axis=0)) / np.where(x.std(axis=0) > 0, x.std(axis=0), 1.0)
    n_t, n = x.shape
    nfft = 2 * n_t
    spec = np.fft.rfft(x, n=nfft, axis=0)
    ii, jj = np.triu_indices(n, 1)
    lags = np.empty(ii.size, dtype=np.float64)
    peaks = np.empty(ii.size, dtype=np.float64)
    for a in range(0, ii.size, 256):
        i, j = ii[a : a + 256], jj[a : a + 256]
        cc = np.fft.irfft(spec[:, j] * np.conj(spec[:, i]), n=nfft, axis=0) / n_t  # cc[l] = Σ x_i[t]·x_j[t+l]
        cc = np.concatenate([cc[-max_lag_s:], cc[: max_lag_s + 1]], axis=0)
        lags[a : a + 256] = np.argmax(cc, axis=0) - max_lag_s
        peaks[a : a + 256] = cc.max(axis=0)
    e = np.asarray(east_m, dtype=np.float64)
    nn = np.asarray(north_m, dtype=np.float64)
    dr = np.stack([e[jj] - e[ii], nn[jj] - nn[ii]], axis=1)
    use = peaks > min_peak
    if use.sum() < 3:
        return CloudMotion(float("nan"), float("nan"), int(use.sum()))
    slowness, *_ = np.linalg.lstsq(dr[use], lags[use], rcond=None)
    norm = float(np.hypot(*slowness))
    towards = float(np.degrees(np.arctan2(slowness[0], slowness[1])))  # clockwise from north
    return CloudMotion(speed_mps=1.0 / norm, from_deg=(towards + 180.0) % 360.0, pairs=int(use.sum()))


# ------------------------------------------------------------------------------------- simulation


def melpitz_scenario(
    series: IrradianceSeries,
    *,
    shadow_fraction: float,
    radius_m: tuple[float, float] | None = None,
    aspect: tuple[float, float] | None = None,
    speed_mps: float = CLOUD_SPEED_MPS,
    wind_from_deg: float = 270.0,
    steps: int = 3600,
    margin_cells: int = MARGIN_CELLS,
) -> tuple[Any, IntArray, IntArray]:
    """A scenario the size of the sensor array, one step = one second, and the cells under the sensors.

    The cell size is ``speed_mps · 1 s`` and the drone speed equals it, so shadows move one cell per
    step at the wind speed. Clouds settings left as None keep the scenario defaults. Returns
    ``(scenario, rows, cols)``. ``margin_cells`` widens the field around the array (a larger field lets
    the model keep radii it would otherwise scale down to half the field's side).
    """
    from farmcover.config import CloudsSection, scenario_from_dict

    cell = float(speed_mps)
    x0 = float(series.east_m.min()) - margin_cells * cell
    y0 = float(series.north_m.max()) + margin_cells * cell
    cols_n = int(np.ceil((series.east_m.max() - x0) / cell)) + margin_cells + 1
    rows_n = int(np.ceil((y0 - series.north_m.min()) / cell)) + margin_cells + 1
    # FieldGrid convention: cell [r, c] spans x0 + c·s … and y0 − (r+1)·s … y0 − r·s (row 0 north)
    cols = np.floor((series.east_m - x0) / cell).astype(np.int64)
    rows = np.floor((y0 - series.north_m) / cell).astype(np.int64)
    clouds: dict[str, Any] = {
        "model": "wind",
        "wind_speed_mps": float(speed_mps),
        "wind_from_deg": float(wind_from_deg),
        "shadow_fraction": float(min(max(shadow_fraction, 0.0), 0.99)),
    }
    if radius_m is not None:
        clouds["radius_m"] = [float(radius_m[0]), float(radius_m[1])]
    if aspect is not None:
        clouds["aspect"] = [float(aspect[0]), float(aspect[1])]
    scenario = scenario_from_dict(
        {
            "name": "hope_melpitz_shadows",
            "description": "HOPE-Melpitz sensor array, 2013-09-08 09:15-10:15 UTC, one step = 1 s",
            "field": {"grid": {"rows": rows_n, "cols": cols_n}},
            "cell": {"size_m": cell},
            "fleet": {"count": 1, "start": [[0, 0]], "speed_mps": cell},
            "clouds": CloudsSection(**clouds).model_dump(mode="json"),
            "episode": {"max_steps": steps + 10},
        },
        where="shadows benchmark scenario",
    )
    return scenario, rows, cols


def simulate_point_shadows(
    scenario: Any, rows: IntArray, cols: IntArray, seeds: Sequence[int], steps: int = 3600
) -> tuple[BoolArray, float]:
    """Run the ``wind`` model ``steps`` steps on ``len(seeds)`` envs: ``bool[steps+1, len(seeds)·points]``.

    Sample 0 is the shadow right after reset; the drone stays put (its coverage does not matter here).
    Also returns the factor the model scaled ``radius_m`` by to fit the field (1.0 when it did not).
    """
    from farmcover.sim import Sim
    from farmcover.sim.actions import STAY

    sim = Sim(scenario, batch_size=len(seeds))
    sim.reset(seeds=list(seeds))
    out = np.empty((steps + 1, len(seeds), rows.size), dtype=bool)
    out[0] = sim.shadow[:, rows, cols]
    actions = np.full((sim.B, sim.k), STAY, dtype=np.int64)
    for t in range(1, steps + 1):
        sim.step(actions)
        out[t] = sim.shadow[:, rows, cols]
    return out.reshape(steps + 1, -1), float(getattr(sim.clouds, "radius_scale", 1.0))


def ks_statistic(a: Any, b: Any) -> tuple[float, float]:
    """Two-sample Kolmogorov–Smirnov statistic and p-value (NaN, NaN when a sample is empty)."""
    from scipy.stats import ks_2samp

    a = np.asarray(a)
    b = np.asarray(b)
    if a.size == 0 or b.size == 0:
        return float("nan"), float("nan")
    res = ks_2samp(a, b)
    return float(res.statistic), float(res.pvalue)


def compare(measured: ShadowStats, simulated: ShadowStats) -> dict[str, Any]:
    """Fractions shaded both ways and the KS statistics of durations and gaps."""
    ks_d, p_d = ks_statistic(measured.durations_s, simulated.durations_s)
    ks_g, p_g = ks_statistic(measured.gaps_s, simulated.gaps_s)
    return {
        "fraction_measured": round(measured.fraction, 4),
        "fraction_simulated": round(simulated.fraction, 4),
        "ks_durations": round(ks_d, 4),
        "ks_durations_pvalue": p_d,
        "ks_gaps": round(ks_g, 4),
        "ks_gaps_pvalue": p_g,
        "simulated": simulated.summary(),
    }


# ------------------------------------------------------------------------------------------ plots


def _ccdf(a: IntArray) -> tuple[FloatArray, FloatArray]:
    x = np.sort(np.asarray(a, dtype=np.float64))
    y = 1.0 - np.arange(x.size) / max(x.size, 1)
    return x, y


def plot_ccdf(path: Path, measured: ShadowStats, sims: dict[str, ShadowStats], title: str) -> None:
    """CCDFs of shadow durations and gaps on log-log axes (measured and each simulated model)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(8.4, 3.8), dpi=80)
    for ax, attr, label in zip(axes, ("durations_s", "gaps_s"), ("shadow duration", "gap"), strict=True):
        x, y = _ccdf(getattr(measured, attr))
        ax.step(x, y, where="post", color="black", lw=1.8, label="measured")
        for (name, st), color in zip(sims.items(), ("tab:red", "tab:blue", "tab:green"), strict=False):
            x, y = _ccdf(getattr(st, attr))
            ax.step(x, y, where="post", color=color, lw=1.2, label=name)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"{label} (s)")
        ax.set_ylabel("P(X ≥ x)")
        ax.grid(True, which="both", alpha=0.25)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=7, frameon=False)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout(rect=(0.0, 0.13, 1.0, 1.0))
    _save(fig, path)
    plt.close(fig)


def plot_index(
    path: Path, csi: ClearSkyIndex, thresholds: Sequence[float], sensor: int = 0, sensor_id: int | None = None
) -> None:
    """Histogram of the pooled clear-sky index with the thresholds, and one sensor's series."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(8.4, 3.0), dpi=80, gridspec_kw={"width_ratios": [1, 1.6]})
    k = csi.k[np.isfinite(csi.k)]
    axes[0].hist(k, bins=np.arange(0.0, 1.3, 0.02), color="0.5")
    axes[1].plot(np.arange(csi.k.shape[0]), csi.k[:, sensor], lw=0.6, color="0.2")
    for th, ls in zip(thresholds, (":", "-", "--"), strict=False):
        for ax in axes:
            (ax.axvline if ax is axes[0] else ax.axhline)(th, color="tab:red", ls=ls, lw=0.9)
    axes[0].set_xlabel("clear-sky index k (all sensors)")
    axes[0].set_ylabel("samples")
    axes[1].set_xlabel("seconds after 09:15 UTC")
    axes[1].set_ylabel("k")
    axes[1].set_title(f"sensor {sensor_id}; thresholds {', '.join(str(t) for t in thresholds)}", fontsize=8)
    fig.tight_layout()
    _save(fig, path)
    plt.close(fig)


def _save(fig: Any, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")


def _write_json(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "w") as f:
        json.dump(data, f, indent=2, allow_nan=True)
        f.write("\n")


# ---------------------------------------------------------------------------------------- pipeline


def measure(
    series: IrradianceSeries, threshold: float = DEFAULT_THRESHOLD, *, calibrate: bool = True
) -> tuple[ShadowStats, ClearSkyIndex]:
    """Shadow statistics of a measured series at a threshold."""
    shaded, csi = measured_shadows(series, threshold, calibrate=calibrate)
    return shadow_statistics(shaded), csi


def simulate(
    series: IrradianceSeries,
    *,
    shadow_fraction: float,
    seeds: Sequence[int] = DEFAULT_SEEDS,
    radius_m: tuple[float, float] | None = None,
    aspect: tuple[float, float] | None = None,
    wind_from_deg: float = 270.0,
    steps: int | None = None,
) -> tuple[ShadowStats, float]:
    """Shadow statistics of the ``wind`` model at the sensor cells over the same length as the series.

    Returns the statistics and the factor the model applied to ``radius_m`` to fit the field.
    """
    n_steps = int(series.ghi.shape[0] - 1) if steps is None else int(steps)
    scenario, rows, cols = melpitz_scenario(
        series,
        shadow_fraction=shadow_fraction,
        radius_m=radius_m,
        aspect=aspect,
        wind_from_deg=wind_from_deg,
        steps=n_steps,
    )
    mask, scale = simulate_point_shadows(scenario, rows, cols, seeds, n_steps)
    return shadow_statistics(mask), scale


def tune(
    series: IrradianceSeries,
    measured: ShadowStats,
    *,
    seeds: Sequence[int],
    wind_from_deg: float = 270.0,
    radius_grid: Sequence[tuple[float, float]] = RADIUS_GRID,
    aspect_grid: Sequence[tuple[float, float]] = ASPECT_GRID,
) -> dict[str, Any]:
    """Grid search: ``radius_m`` first (default aspect), then ``aspect`` at the best radius; minimises KS."""
    trials: list[dict[str, Any]] = []

    def trial(radius: tuple[float, float], aspect: tuple[float, float] | None) -> dict[str, Any]:
        st, scale = simulate(
            series,
            shadow_fraction=measured.fraction,
            seeds=seeds,
            radius_m=radius,
            aspect=aspect,
            wind_from_deg=wind_from_deg,
        )
        ks, _ = ks_statistic(measured.durations_s, st.durations_s)
        row = {
            "radius_m": list(radius),
            "radius_effective_m": [round(radius[0] * scale, 1), round(radius[1] * scale, 1)],
            "aspect": None if aspect is None else list(aspect),
            "ks_durations": round(ks, 4),
            "fraction_simulated": round(st.fraction, 4),
            "n_durations": int(st.durations_s.size),
            "median_duration_s": float(np.median(st.durations_s)) if st.durations_s.size else None,
        }
        trials.append(row)
        return row

    best = min((trial(r, None) for r in radius_grid), key=lambda r: r["ks_durations"])
    radius = (float(best["radius_m"][0]), float(best["radius_m"][1]))
    for a in aspect_grid:
        row = trial(radius, a)
        if row["ks_durations"] < best["ks_durations"]:
            best = row
    return {"best": best, "trials": trials}


def simulate_mixture(
    series: IrradianceSeries,
    *,
    shadow_fraction: float,
    share_large: float,
    seeds: Sequence[int],
    small_m: tuple[float, float] = MIXTURE_SMALL_M,
    large_m: tuple[float, float] = MIXTURE_LARGE_M,
    wind_from_deg: float = 270.0,
) -> ShadowStats:
    """Two independent ``wind`` populations, small and large clouds, whose shadows are OR-ed.

    The union of two independent Poisson ellipse fields is one Poisson field whose size law is the mixture,
    so this measures what a heavier-tailed radius distribution would give without changing the model. The
    fractions multiply: ``1 − f = (1 − f_small)(1 − f_large)`` with ``f_large = 1 − (1 − f)^share``.
    """
    n_steps = int(series.ghi.shape[0] - 1)
    masks = []
    for radius, share, offset in ((small_m, 1.0 - share_large, 0), (large_m, share_large, 100_000)):
        f = 1.0 - (1.0 - shadow_fraction) ** share
        scenario, rows, cols = melpitz_scenario(
            series, shadow_fraction=f, radius_m=radius, wind_from_deg=wind_from_deg, steps=n_steps
        )
        mask, _ = simulate_point_shadows(scenario, rows, cols, [s + offset for s in seeds], n_steps)
        masks.append(mask)
    return shadow_statistics(masks[0] | masks[1])


def run(
    out_dir: str | Path | None = None,
    json_out: bool = False,
    *,
    data_path: str | Path | None = None,
    seeds: Sequence[int] = DEFAULT_SEEDS,
    sensors: Sequence[int] | None = None,
    do_tune: bool = True,
    figures: bool = True,
) -> dict[str, Any]:
    """Compute the whole comparison; write ``shadows.json`` and the PNG figures into ``out_dir``.

    Args:
        out_dir: folder for ``shadows.json``, ``shadows_ccdf.png`` and ``shadows_index.png``; nothing is
            written when None.
        json_out: print the result as JSON instead of a short table.
        data_path: the HOPE-Melpitz ``.h5`` file (default ``../shared/data/cloud/hope_melpitz_1s.h5``).
        seeds: seeds of the simulated hours (the grid search uses the first half, at least two).
        sensors: column indices of the sensors to use (all 50 when None).
        do_tune: run the grid search over ``radius_m`` / ``aspect``.
        figures: write the PNG figures (needs ``out_dir``).

    Returns:
        The result dictionary (also written as ``shadows.json``).
    """
    from farmcover.config import CloudsSection

    t0 = time.perf_counter()
    series = load_melpitz(data_path)
    if sensors is not None:
        series = series.subset(list(sensors))
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise FarmcoverError("benchmark shadows: give at least one seed")
    measured, csi = measure(series, DEFAULT_THRESHOLD)
    motion = cloud_motion(csi.k, series.east_m, series.north_m)
    wind_from = round(motion.from_deg, 1) if np.isfinite(motion.from_deg) else 270.0
    sensitivity = []
    for calibrate in (True, False):
        for th in SENSITIVITY_THRESHOLDS:
            st, c = measure(series, th, calibrate=calibrate)
            sensitivity.append({"threshold": th, "clear_sky_scale": round(c.scale, 4), **st.summary()})
    defaults = CloudsSection()
    result: dict[str, Any] = {
        "data": {
            "file": str(Path(data_path) if data_path is not None else default_data_path()),
            "sensors": series.n_sensors,
            "seconds": int(series.ghi.shape[0]),
            "start_utc": str(series.times[0]),
            "end_utc": str(series.times[-1]),
            "citation": "Macke et al. 2017, ACP 17, 4887, doi:10.5194/acp-17-4887-2017",
        },
        "clear_sky": {
            "model": "Haurwitz (1945) at the Almanac low-precision sun position, scaled to direct sun",
            "zenith_deg_start": round(float(csi.zenith_deg[0]), 3),
            "zenith_deg_end": round(float(csi.zenith_deg[-1]), 3),
            "ghi_clear_start": round(float(csi.ghi_clear[0]), 1),
            "ghi_clear_end": round(float(csi.ghi_clear[-1]), 1),
            "scale": round(csi.scale, 4),
        },
        "cloud_motion": {
            "speed_mps": round(motion.speed_mps, 2),
            "from_deg": round(motion.from_deg, 1),
            "pairs": motion.pairs,
        },
        "threshold": DEFAULT_THRESHOLD,
        "measured": measured.summary(),
        "sensitivity": sensitivity,
        "simulation": {
            "wind_speed_mps": CLOUD_SPEED_MPS,
            "wind_from_deg": wind_from,
            "cell_size_m": CLOUD_SPEED_MPS,
            "step_s": 1.0,
            "steps": int(series.ghi.shape[0] - 1),
            "seeds": seeds,
            "shadow_fraction": round(measured.fraction, 4),
        },
    }
    sims: dict[str, ShadowStats] = {}
    default_stats, default_scale = simulate(
        series, shadow_fraction=measured.fraction, seeds=seeds, wind_from_deg=wind_from
    )
    sims[f"wind, defaults (radius {defaults.radius_m[0]:g}–{defaults.radius_m[1]:g} m)"] = default_stats
    result["defaults"] = {
        "radius_m": list(defaults.radius_m),
        "radius_effective_m": [round(r * default_scale, 1) for r in defaults.radius_m],
        "aspect": list(defaults.aspect),
        **compare(measured, default_stats),
    }
    if do_tune:
        search = tune(series, measured, seeds=seeds[: max(2, len(seeds) // 2)], wind_from_deg=wind_from)
        best = search["best"]
        radius = (float(best["radius_m"][0]), float(best["radius_m"][1]))
        a = best["aspect"]
        aspect = defaults.aspect if a is None else (float(a[0]), float(a[1]))
        tuned_stats, tuned_scale = simulate(
            series,
            shadow_fraction=measured.fraction,
            seeds=seeds,
            radius_m=radius,
            aspect=aspect,
            wind_from_deg=wind_from,
        )
        label = f"wind, tuned (radius {radius[0]:g}–{radius[1]:g} m, aspect {aspect[0]:g}–{aspect[1]:g})"
        sims[label] = tuned_stats
        result["tuned"] = {
            "radius_m": list(radius),
            "radius_effective_m": [round(r * tuned_scale, 1) for r in radius],
            "aspect": list(aspect),
            **compare(measured, tuned_stats),
        }
        result["grid_search"] = search["trials"]
        mixtures = []
        best_mix: tuple[float, ShadowStats] | None = None
        for share in MIXTURE_SHARES:
            st = simulate_mixture(
                series,
                shadow_fraction=measured.fraction,
                share_large=share,
                seeds=seeds,
                wind_from_deg=wind_from,
            )
            row = {
                "small_radius_m": list(MIXTURE_SMALL_M),
                "large_radius_m": list(MIXTURE_LARGE_M),
                "share_large": share,
                **compare(measured, st),
            }
            mixtures.append(row)
            if best_mix is None or row["ks_durations"] < compare(measured, best_mix[1])["ks_durations"]:
                best_mix = (share, st)
        result["mixtures"] = mixtures
        # does the ranking of defaults and tuned values survive another threshold?
        by_threshold = []
        for th in SENSITIVITY_THRESHOLDS:
            m_th, _ = measure(series, th)
            th_row: dict[str, Any] = {"threshold": th, "fraction_measured": round(m_th.fraction, 4)}
            for name, rad, asp in (("defaults", None, None), ("tuned", radius, aspect)):
                st_th, _ = simulate(
                    series,
                    shadow_fraction=m_th.fraction,
                    seeds=seeds[: max(2, len(seeds) // 2)],
                    radius_m=rad,
                    aspect=asp,
                    wind_from_deg=wind_from,
                )
                th_row[f"ks_durations_{name}"] = round(
                    ks_statistic(m_th.durations_s, st_th.durations_s)[0], 4
                )
            by_threshold.append(th_row)
        result["threshold_sensitivity"] = by_threshold
        if best_mix is not None:
            sims[f"two populations ({best_mix[0]:g} of the shadow in large clouds)"] = best_mix[1]
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    if out_dir is not None:
        out = Path(out_dir)
        if figures:
            plot_index(out / "shadows_index.png", csi, SENSITIVITY_THRESHOLDS, 0, int(series.sensor_ids[0]))
            plot_ccdf(
                out / "shadows_ccdf.png",
                measured,
                sims,
                f"HOPE-Melpitz 2013-09-08 09:15–10:15 UTC, k < {DEFAULT_THRESHOLD}, "
                f"{series.n_sensors} sensors, {len(seeds)} simulated hours",
            )
        _write_json(out / "shadows.json", result)
    if json_out:
        print(json.dumps(result, indent=2))
    else:
        print(_table(result))
    return result


def _table(result: dict[str, Any]) -> str:
    m = result["measured"]
    lines = [
        f"HOPE-Melpitz {result['data']['start_utc']} … {result['data']['end_utc']} UTC, "
        f"{result['data']['sensors']} sensors; clear-sky scale {result['clear_sky']['scale']}, "
        f"k < {result['threshold']}; cloud motion {result['cloud_motion']['speed_mps']} m/s "
        f"from {result['cloud_motion']['from_deg']}°",
        f"{'':28s} {'shaded':>7s} {'per h':>6s} {'n runs':>7s} {'median s':>9s} {'p90 s':>7s} "
        f"{'KS dur':>7s} {'KS gap':>7s}",
        f"{'measured':28s} {m['fraction_shaded']:7.3f} {m['shadows_per_point_hour']:6.1f} "
        f"{m['durations_s']['n']:7d} "
        f"{m['durations_s'].get('median', float('nan')):9.1f} "
        f"{m['durations_s'].get('p90', float('nan')):7.1f}",
    ]
    for key in ("defaults", "tuned"):
        if key not in result:
            continue
        r = result[key]
        s = r["simulated"]["durations_s"]
        label = f"wind {key} r={r['radius_m'][0]:g}-{r['radius_m'][1]:g}"
        lines.append(
            f"{label:28s} {r['fraction_simulated']:7.3f} {r['simulated']['shadows_per_point_hour']:6.1f} "
            f"{s['n']:7d} {s.get('median', float('nan')):9.1f} "
            f"{s.get('p90', float('nan')):7.1f} {r['ks_durations']:7.3f} {r['ks_gaps']:7.3f}"
        )
    for r in result.get("mixtures", []):
        s = r["simulated"]["durations_s"]
        label = f"two populations, {r['share_large']:g} large"
        lines.append(
            f"{label:28s} {r['fraction_simulated']:7.3f} {r['simulated']['shadows_per_point_hour']:6.1f} "
            f"{s['n']:7d} {s.get('median', float('nan')):9.1f} "
            f"{s.get('p90', float('nan')):7.1f} {r['ks_durations']:7.3f} {r['ks_gaps']:7.3f}"
        )
    lines.append(f"wall {result['wall_s']} s")
    return "\n".join(lines)
