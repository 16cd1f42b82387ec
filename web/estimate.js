// The size of a case before it is submitted: its particle count, from the lattice the core
// builds (core/src/geometry.cpp, LatticeGenerator: sites per direction are the nearest whole
// number of cells over the extent, centred on it; only sites inside the shape count).

const cells = (extent, h) => Math.max(1, Math.round(extent / h));

// The particle count of `doc`, or null when the geometry or discretization is incomplete.
export function particleCount(doc) {
  const g = doc?.geometry, d = doc?.discretization;
  const h = d?.spacing;
  if (!g || !(h > 0)) return null;
  let lo, hi;
  if (g.shape === 'box') {
    if (!Array.isArray(g.min) || !Array.isArray(g.max)) return null;
    [lo, hi] = [g.min, g.max];
  } else if (g.shape === 'cylinder') {
    const a = { x: 0, y: 1, z: 2 }[g.axis ?? 'z'];
    if (!Array.isArray(g.base) || !(g.radius > 0) || !(g.length > 0) || a === undefined) return null;
    lo = g.base.map((b, k) => (k === a ? b : b - g.radius));
    hi = g.base.map((b, k) => (k === a ? b + g.length : b + g.radius));
  } else if (g.shape === 'scb') {
    if (!(g.radius > 0) || !(g.thickness > 0)) return null;
    lo = [-g.radius, 0, -g.thickness / 2];
    hi = [g.radius, g.radius, g.thickness / 2];
  } else return null;
  const nx = cells(hi[0] - lo[0], h), ny = cells(hi[1] - lo[1], h);
  const layered = d.thickness?.mode === 'layers';
  const nz = layered ? d.thickness.layers : cells(hi[2] - lo[2], h);
  const dz = layered ? d.thickness.layer_spacing ?? h : h;
  if (!(nx * ny * nz <= 5e8)) return null; // the server refuses such a body anyway
  const x0 = 0.5 * (lo[0] + hi[0]) - 0.5 * (nx - 1) * h;
  const y0 = 0.5 * (lo[1] + hi[1]) - 0.5 * (ny - 1) * h;
  const z0 = 0.5 * (lo[2] + hi[2]) - 0.5 * (nz - 1) * dz;
  if (g.shape === 'box') return nx * ny * nz;
  // Sites inside the shape: one layer for the shapes whose section does not change with z.
  const inside = (x, y, z) => {
    if (g.shape === 'scb') {
      if (y < 0 || x * x + y * y > g.radius * g.radius) return false;
      const w = g.notch?.width ?? 0;
      return !(w > 0 && Math.abs(x) < 0.5 * w && y < (g.notch?.length ?? 0));
    }
    const p = [x, y, z];
    let r2 = 0;
    for (let k = 0; k < 3; ++k) if (k !== { x: 0, y: 1, z: 2 }[g.axis ?? 'z']) r2 += (p[k] - g.base[k]) ** 2;
    return r2 <= g.radius * g.radius;
  };
  let n = 0;
  const perLayer = g.shape === 'scb' || (g.axis ?? 'z') === 'z';
  for (let k = 0; k < (perLayer ? 1 : nz); ++k)
    for (let j = 0; j < ny; ++j) for (let i = 0; i < nx; ++i) if (inside(x0 + i * h, y0 + j * h, z0 + k * dz)) ++n;
  return perLayer ? n * nz : n;
}
