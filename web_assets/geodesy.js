"use strict";
// WGS-84 for the chart's graticule, tiles and cursor readout: the mission's local frame
// ([north_m, east_m] from its origin, SPEC 2) <-> latitude/longitude, through ECEF as pymap3d does
// on the server (missions/geodetic.py, which every import and export uses). Display only: within
// 10 km of the origin this agrees with the server to about a centimetre.

const WGS84_A_M = 6378137.0;
const WGS84_F = 1 / 298.257223563;
const WGS84_E2 = WGS84_F * (2 - WGS84_F);
const DEG = Math.PI / 180;

function geodeticToEcef(latDeg, lonDeg, heightM) {
  const lat = latDeg * DEG, lon = lonDeg * DEG;
  const n = WGS84_A_M / Math.sqrt(1 - WGS84_E2 * Math.sin(lat) ** 2);
  return [(n + heightM) * Math.cos(lat) * Math.cos(lon), (n + heightM) * Math.cos(lat) * Math.sin(lon),
          (n * (1 - WGS84_E2) + heightM) * Math.sin(lat)];
}

function ecefToGeodetic(x, y, z) {  // fixed-point on the latitude (converges in a few steps off the poles)
  const lon = Math.atan2(y, x), p = Math.hypot(x, y);
  let lat = Math.atan2(z, p * (1 - WGS84_E2)), height = 0;
  for (let k = 0; k < 6; k += 1) {
    const n = WGS84_A_M / Math.sqrt(1 - WGS84_E2 * Math.sin(lat) ** 2);
    height = p / Math.cos(lat) - n;
    lat = Math.atan2(z, p * (1 - WGS84_E2 * n / (n + height)));
  }
  return [lat / DEG, lon / DEG, height];
}

class LocalFrame {
  constructor(origin) {
    this.lat0 = origin.lat_deg; this.lon0 = origin.lon_deg; this.h0 = origin.alt_m || 0;
    this.ref = geodeticToEcef(this.lat0, this.lon0, this.h0);
    const la = this.lat0 * DEG, lo = this.lon0 * DEG;
    this.north = [-Math.sin(la) * Math.cos(lo), -Math.sin(la) * Math.sin(lo), Math.cos(la)];
    this.east = [-Math.sin(lo), Math.cos(lo), 0];
    this.up = [Math.cos(la) * Math.cos(lo), Math.cos(la) * Math.sin(lo), Math.sin(la)];
  }

  toLocal(latDeg, lonDeg) {  // [north_m, east_m] of the surface point
    const p = geodeticToEcef(latDeg, lonDeg, this.h0);
    const d = [p[0] - this.ref[0], p[1] - this.ref[1], p[2] - this.ref[2]];
    const dot = (v) => v[0] * d[0] + v[1] * d[1] + v[2] * d[2];
    return [dot(this.north), dot(this.east)];
  }

  toGeodetic(northM, eastM) {  // [lat_deg, lon_deg] below the tangent-plane point
    const p = [0, 1, 2].map((i) => this.ref[i] + northM * this.north[i] + eastM * this.east[i]);
    const [lat, lon] = ecefToGeodetic(p[0], p[1], p[2]);
    return [lat, ((lon + 540) % 360) - 180];
  }
}

function formatLatLon(latDeg, lonDeg, digits = 5) {
  const ns = latDeg >= 0 ? "N" : "S", ew = lonDeg >= 0 ? "E" : "W";
  return `${Math.abs(latDeg).toFixed(digits)}\u00b0 ${ns}  ${Math.abs(lonDeg).toFixed(digits)}\u00b0 ${ew}`;
}
