"""Routes: waypoints, legs and speeds over ground, on the WGS84 ellipsoid.

The ``route`` module turns a list of waypoints (lon, lat) with the speed over ground of each leg
into geodesic legs (pyproj.Geod: distances, courses) and into the position, course and speed of
a vessel at any time since it left the first waypoint. Distances and courses are geodesics on
WGS84, never flat-earth formulas.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from pyproj import Geod

from .constants import KNOT
from .errors import RouteError

__all__ = ["GEOD", "Route", "Track"]

#: The ellipsoid every distance and course is computed on.
GEOD = Geod(ellps="WGS84")


@dataclass(frozen=True)
class Track:
    """A vessel's kinematics sampled at its step times.

    Attributes
    ----------
    tau : numpy.ndarray
        Time since leaving the first waypoint. [s]
    lon, lat : numpy.ndarray
        Position. [°E], [°N]
    course : numpy.ndarray
        Course over ground, clockwise from North (the bow's heading). [°]
    speed : numpy.ndarray
        Speed over ground. [m s⁻¹]
    leg : numpy.ndarray of int
        Index of the leg sailed at that time.
    """

    tau: np.ndarray
    lon: np.ndarray
    lat: np.ndarray
    course: np.ndarray
    speed: np.ndarray
    leg: np.ndarray


@dataclass(frozen=True)
class Route:
    """Waypoints and the speed over ground of each leg.

    Parameters
    ----------
    lon, lat : tuple of float
        Waypoints from start to end. [°E], [°N]
    speeds_kn : tuple of float
        Speed over ground of each leg (one fewer than waypoints), > 0. [kn]
    name : str
        Label for messages and plots.
    """

    lon: tuple
    lat: tuple
    speeds_kn: tuple
    name: str = "route"

    def __post_init__(self):
        lon, lat, spd = (tuple(float(v) for v in x) for x in (self.lon, self.lat, self.speeds_kn))
        object.__setattr__(self, "lon", lon)
        object.__setattr__(self, "lat", lat)
        object.__setattr__(self, "speeds_kn", spd)
        if len(lon) != len(lat):
            raise RouteError(
                f"route '{self.name}': {len(lon)} longitudes but {len(lat)} latitudes"
            )
        if len(lon) < 2:
            raise RouteError(
                f"route '{self.name}' has {len(lon)} waypoint(s); expected at least 2 "
                "(port and site)"
            )
        if len(spd) != len(lon) - 1:
            raise RouteError(
                f"route '{self.name}' has {len(spd)} leg speed(s) for {len(lon) - 1} leg(s); "
                "expected one speed per leg"
            )
        for i, (x, y) in enumerate(zip(lon, lat, strict=True)):
            if not (-180.0 <= x <= 360.0 and -90.0 <= y <= 90.0):
                raise RouteError(
                    f"route '{self.name}' waypoint {i} = ({x}, {y}); expected lon in [−180, 360], "
                    "lat in [−90, 90]"
                )
        for i, s in enumerate(spd):
            if not (np.isfinite(s) and s > 0):
                raise RouteError(
                    f"route '{self.name}' leg {i} speed = {s} kn; expected > 0 on a transit leg"
                )
        for i, d in enumerate(self.leg_lengths):
            if d < 1.0:
                raise RouteError(
                    f"route '{self.name}' leg {i} from ({lon[i]}, {lat[i]}) to "
                    f"({lon[i + 1]}, {lat[i + 1]}) has length {d:.2f} m; expected a leg of "
                    "non-zero length (remove the repeated waypoint)"
                )

    @classmethod
    def from_points(cls, points, *, name="route"):
        """From ``[(lon, lat, speed_kn), …]``: the speed of the leg starting at that point (the
        last point's speed is ignored)."""
        pts = [tuple(p) for p in points]
        if len(pts) < 2:
            raise RouteError(f"route '{name}' has {len(pts)} waypoint(s); expected at least 2")
        return cls(
            lon=tuple(p[0] for p in pts),
            lat=tuple(p[1] for p in pts),
            speeds_kn=tuple(p[2] for p in pts[:-1]),
            name=name,
        )

    def reversed(self, *, speeds_kn=None, name=None):
        """The same track sailed back. ``speeds_kn``: None (the same legs' speeds, in reverse
        order), one number for every leg, or one speed per leg of the way back. [kn]"""
        if speeds_kn is None:
            spd = tuple(reversed(self.speeds_kn))
        elif np.ndim(speeds_kn) == 0:
            spd = (float(speeds_kn),) * len(self.speeds_kn)
        else:
            spd = tuple(speeds_kn)
        return Route(
            lon=self.lon[::-1], lat=self.lat[::-1], speeds_kn=spd,
            name=name or f"{self.name} (back)",
        )

    @cached_property
    def _legs(self):
        az, _, dist = GEOD.inv(self.lon[:-1], self.lat[:-1], self.lon[1:], self.lat[1:])
        return np.asarray(az, dtype=float), np.asarray(dist, dtype=float)

    @property
    def leg_lengths(self):
        """Geodesic length of each leg. [m]"""
        return self._legs[1]

    @property
    def length(self):
        """Total length. [m]"""
        return float(self.leg_lengths.sum())

    @property
    def leg_durations(self):
        """Time to sail each leg at its speed. [s]"""
        return self.leg_lengths / (np.asarray(self.speeds_kn) * KNOT)

    @property
    def duration(self):
        """Time to sail the whole route. [s]"""
        return float(self.leg_durations.sum())

    def along_track(self, tau):
        """Leg index and distance into that leg after ``tau`` seconds (clamped to the route)."""
        tau = np.clip(np.asarray(tau, dtype=float), 0.0, self.duration)
        ends = np.cumsum(self.leg_durations)
        leg = np.minimum(np.searchsorted(ends, tau, side="right"), len(ends) - 1)
        start = np.concatenate([[0.0], ends[:-1]])[leg]
        dist = (tau - start) * np.asarray(self.speeds_kn)[leg] * KNOT
        return leg, np.minimum(dist, self.leg_lengths[leg])

    def at_distance(self, distance):
        """Position, course and leg speed after ``distance`` metres along the route (clamped).

        Returns ``(lon, lat, course, planned_speed, leg)``; the speed is the leg's planned speed
        over ground [m s⁻¹]. Agents whose speed is adapted advance by distance, not by time.
        """
        d = np.clip(np.asarray(distance, dtype=float), 0.0, self.length)
        ends = np.cumsum(self.leg_lengths)
        leg = np.minimum(np.searchsorted(ends, d, side="right"), len(ends) - 1)
        into = d - np.concatenate([[0.0], ends[:-1]])[leg]
        az0, _ = self._legs
        lon, lat, back = GEOD.fwd(np.asarray(self.lon)[leg], np.asarray(self.lat)[leg], az0[leg],
                                  np.minimum(into, self.leg_lengths[leg]))  # fmt: skip
        course = np.mod(np.asarray(back, dtype=float) + 180.0, 360.0)
        return (np.asarray(lon, dtype=float), np.asarray(lat, dtype=float), course,
                np.asarray(self.speeds_kn)[leg] * KNOT, leg)

    def advance(self, distance, dt, *, factor=1.0, floor=0.0):
        """Distance along the route after sailing ``dt`` seconds from ``distance``.

        Each leg is sailed at ``max(factor × its planned speed, min(floor, planned))``, so a leg
        change inside the step is followed exactly (with ``factor = 1`` this is the closed form
        of :meth:`along_track`). [m]
        """
        d = np.asarray(distance, dtype=float).copy()
        left = np.broadcast_to(np.asarray(dt, dtype=float), d.shape).copy()
        factor = np.broadcast_to(np.asarray(factor, dtype=float), d.shape)
        ends = np.cumsum(self.leg_lengths)
        plan = np.asarray(self.speeds_kn) * KNOT
        for _ in range(len(ends) + 1):
            going = (left > 1e-12) & (d < self.length - 1e-9)
            if not going.any():
                break
            leg = np.minimum(np.searchsorted(ends, d, side="right"), len(ends) - 1)
            v = np.maximum(factor * plan[leg], np.minimum(floor, plan[leg]))
            to_end = (ends[leg] - d) / v
            step = np.where(going, np.minimum(left, to_end), 0.0)
            d = np.where(going, np.where(step >= to_end, ends[leg], d + v * step), d)
            left = left - step
        return np.minimum(d, self.length)

    def track(self, tau) -> Track:
        """Position, course and speed over ground at the times ``tau`` since departure.

        Parameters
        ----------
        tau : array-like
            Times since leaving the first waypoint, clamped to [0, duration]. [s]

        Notes
        -----
        Each point lies on its leg's geodesic (pyproj ``Geod.fwd`` from the leg start with the
        leg's initial azimuth); the course is the geodesic's forward azimuth at that point.
        """
        tau = np.asarray(tau, dtype=float)
        leg, dist = self.along_track(tau)
        az0, _ = self._legs
        lon0 = np.asarray(self.lon)[leg]
        lat0 = np.asarray(self.lat)[leg]
        lon, lat, back = GEOD.fwd(lon0, lat0, az0[leg], dist)
        course = np.mod(np.asarray(back, dtype=float) + 180.0, 360.0)
        speed = np.asarray(self.speeds_kn)[leg] * KNOT
        return Track(
            tau=tau, lon=np.asarray(lon, dtype=float), lat=np.asarray(lat, dtype=float),
            course=course, speed=speed, leg=leg,
        )

    def densify(self, spacing_m=100.0):
        """Points every ``spacing_m`` metres along the legs (for land checks and maps)."""
        lons, lats = [self.lon[0]], [self.lat[0]]
        for i, d in enumerate(self.leg_lengths):
            n = max(int(np.ceil(d / spacing_m)), 1)
            pts = GEOD.npts(self.lon[i], self.lat[i], self.lon[i + 1], self.lat[i + 1], n - 1)
            lons += [p[0] for p in pts] + [self.lon[i + 1]]
            lats += [p[1] for p in pts] + [self.lat[i + 1]]
        return np.asarray(lons), np.asarray(lats)
