"""The reference field: the World Magnetic Model at the flight's place and date.

The model is NOAA/BGS's World Magnetic Model (WMM2010 ... WMM2025, each valid five years;
WMM2025 from 2025.0 to 2030.0) as the ``pygeomag`` package evaluates it (a port of NOAA's
``geomag`` program, MIT licence). Its output is the main field's north, east and down
components in nanotesla; here they are milligauss (1 mGauss = 100 nT).

The date is the log's start time (``FlightLog.meta["start_wall_time"]``, or the GPS time
of a stream's ``wall_time`` column); without one the middle of the newest model's epoch is
assumed and said so. The WMM is a model of the core field: it leaves out crustal anomalies
(hundreds of nT, more near iron ore or steel structures) and the day's external variation
(tens of nT).
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

__all__ = ["ReferenceField", "wmm_field", "decimal_year", "field_from_components",
           "NT_PER_MGAUSS"]

#: nanotesla per milligauss
NT_PER_MGAUSS = 100.0


@dataclass(frozen=True)
class ReferenceField:
    """The Earth's field at the flight's place and date.

    Attributes
    ----------
    ned_mgauss : ndarray (3,)
        North, east, down components (mGauss).
    model : str
        ``"WMM2025"`` etc., or ``"estimated from the flight"``.
    date : str
        ISO date the model was evaluated at.
    date_source : str
        Where the date came from (the log's start time, or the assumption).
    lat_deg, lon_deg, height_m : float
        Where (WGS-84; height above the ellipsoid, or mean sea level as the log gives it).
    notes : list of str
        What the reader of the result should know (date assumed, outside the model's
        epoch, estimated instead of modelled).
    """

    ned_mgauss: np.ndarray
    model: str
    date: str
    date_source: str
    lat_deg: float
    lon_deg: float
    height_m: float
    notes: list[str] = field(default_factory=list)

    @property
    def total_mgauss(self) -> float:
        """Total intensity ``|m|`` (mGauss)."""
        return float(np.linalg.norm(self.ned_mgauss))

    @property
    def horizontal_mgauss(self) -> float:
        """Horizontal intensity ``sqrt(N^2 + E^2)`` (mGauss)."""
        return float(np.hypot(self.ned_mgauss[0], self.ned_mgauss[1]))

    @property
    def declination_deg(self) -> float:
        """Declination ``atan2(E, N)`` (deg, east of true north positive)."""
        return math.degrees(math.atan2(self.ned_mgauss[1], self.ned_mgauss[0]))

    @property
    def inclination_deg(self) -> float:
        """Inclination (dip) ``atan2(D, H)`` (deg, positive pointing down)."""
        return math.degrees(math.atan2(self.ned_mgauss[2], self.horizontal_mgauss))

    def as_json(self) -> dict[str, Any]:
        """The result's ``reference_field`` entry (mGauss, deg)."""
        n, e, d = (float(v) for v in self.ned_mgauss)
        return {"model": self.model, "date": self.date, "date_source": self.date_source,
                "lat_deg": self.lat_deg, "lon_deg": self.lon_deg, "height_m": self.height_m,
                "north_mgauss": n, "east_mgauss": e, "down_mgauss": d,
                "total_mgauss": self.total_mgauss, "declination_deg": self.declination_deg,
                "inclination_deg": self.inclination_deg, "notes": list(self.notes)}


def decimal_year(unix_time: float) -> float:
    """Decimal year of a Unix time (s), as the WMM takes its date."""
    t = _dt.datetime.fromtimestamp(float(unix_time), tz=_dt.timezone.utc)
    start = _dt.datetime(t.year, 1, 1, tzinfo=_dt.timezone.utc)
    end = _dt.datetime(t.year + 1, 1, 1, tzinfo=_dt.timezone.utc)
    return t.year + (t - start).total_seconds() / (end - start).total_seconds()


def _model_for(year: float) -> tuple[str, bool]:
    """The WMM coefficient file valid at ``year`` (``pygeomag``'s names), and whether the
    date lies inside its five-year epoch."""
    epochs = [(2010.0, "WMM_2010.COF"), (2015.0, "WMM_2015v2.COF"), (2020.0, "WMM_2020.COF"),
              (2025.0, "WMM_2025.COF")]
    name = epochs[0][1]
    for start, cof in epochs:
        if year >= start:
            name = cof
    first, last = epochs[0][0], epochs[-1][0] + 5.0
    return name, first <= year < last


def wmm_field(lat_deg: float, lon_deg: float, height_m: float,
              unix_time: float | None) -> ReferenceField:
    """The World Magnetic Model's main field at a place and time.

    Parameters
    ----------
    lat_deg, lon_deg : float
        WGS-84 geodetic latitude and longitude (deg).
    height_m : float
        Height (m; the WMM takes height above the ellipsoid, a few tens of metres of
        geoid difference change the field by well under 0.1 mGauss).
    unix_time : float or None
        The flight's date as a Unix time (s); None: 2027.5 (the middle of WMM2025's
        epoch) is assumed, and a note says so.

    Returns
    -------
    ReferenceField
        ``pygeomag.GeoMag.calculate``'s X (north), Y (east), Z (down), nT / 100.
    """
    from pygeomag import GeoMag

    notes: list[str] = []
    if unix_time is None or not np.isfinite(unix_time) or unix_time < 946684800.0:
        year, source = 2027.5, "assumed (the log has no date)"
        notes.append("the log carries no date: the field of 2027-07-01 (WMM2025) is assumed; "
                     "the WMM changes by about 0.1 deg of declination and 0.1 % of intensity "
                     "a year")
    else:
        year, source = decimal_year(unix_time), "the log's start time"
    cof, inside = _model_for(year)
    if not inside:
        notes.append(f"the date ({year:.2f}) lies outside the WMM epochs this package holds "
                     f"(2010-2030): {cof} is extrapolated")
    g = GeoMag(coefficients_file=f"wmm/{cof}")
    r = g.calculate(glat=float(lat_deg), glon=float(lon_deg), alt=float(height_m) / 1000.0,
                    time=float(year), allow_date_outside_lifespan=True)
    y0 = int(year)
    frac = year - y0
    days = (_dt.date(y0 + 1, 1, 1) - _dt.date(y0, 1, 1)).days
    date = (_dt.date(y0, 1, 1) + _dt.timedelta(days=int(frac * days))).isoformat()
    model = "WMM" + cof[4:8]
    ned = np.array([r.x, r.y, r.z], float) / NT_PER_MGAUSS
    return ReferenceField(ned, model, date, source, float(lat_deg), float(lon_deg),
                          float(height_m), notes)


def field_from_components(ref: ReferenceField, total_mgauss: float, inclination_deg: float,
                          why: str) -> ReferenceField:
    """``ref`` with its intensity and inclination replaced by values estimated from the
    flight (the declination kept: a compass alone cannot give it), and a note saying why."""
    inc = math.radians(inclination_deg)
    dec = math.radians(ref.declination_deg)
    h = total_mgauss * math.cos(inc)
    ned = np.array([h * math.cos(dec), h * math.sin(dec), total_mgauss * math.sin(inc)])
    return replace(ref, ned_mgauss=ned, model=f"{ref.model} declination, intensity and "
                   "inclination estimated from the flight", notes=[*ref.notes, why])
