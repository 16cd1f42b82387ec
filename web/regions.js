// The case's named regions (grips, supports, the apex) as the page draws them: which
// particles each holds and its outline in the face-on picture. Shapes follow
// proto/schemas/case.schema.json (#/$defs/region).

const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];

// A membership test p = [x, y, z] -> bool, or null for a shape this page does not know.
export function regionTest(region) {
  switch (region?.type) {
    case 'box': {
      const { min, max } = region;
      return (p) => p[0] >= min[0] && p[0] <= max[0] && p[1] >= min[1] && p[1] <= max[1] && p[2] >= min[2] && p[2] <= max[2];
    }
    case 'sphere': {
      const r2 = region.radius ** 2;
      return (p) => dot(sub(p, region.center), sub(p, region.center)) <= r2;
    }
    case 'cylinder': {
      const a = region.axis;
      const a2 = dot(a, a);
      const r2 = region.radius ** 2;
      return (p) => {
        const d = sub(p, region.base);
        const t = dot(d, a) / a2;
        return t >= 0 && t <= 1 && dot(d, d) - t * t * a2 <= r2;
      };
    }
    case 'near_line': {
      const u = region.direction;
      const u2 = dot(u, u);
      const r2 = region.radius ** 2;
      return (p) => {
        const d = sub(p, region.point);
        const t = dot(d, u);
        return dot(d, d) - (t * t) / u2 <= r2;
      };
    }
    default:
      return null;
  }
}

// The regions the stages drive or hold, in the order the case names them:
// [{name, region, mask: Uint8Array(n) with 1 for its particles, count}].
export function drivenRegions(caseDoc, xyz) {
  const used = new Set();
  for (const stage of caseDoc?.stages ?? []) for (const d of stage.drives ?? []) used.add(d.region);
  const n = xyz.length / 3;
  const out = [];
  for (const [name, region] of Object.entries(caseDoc?.regions ?? {})) {
    if (!used.has(name)) continue;
    const inside = regionTest(region);
    if (!inside) continue;
    const mask = new Uint8Array(n);
    let count = 0;
    const p = [0, 0, 0];
    for (let i = 0; i < n; ++i) {
      p[0] = xyz[3 * i];
      p[1] = xyz[3 * i + 1];
      p[2] = xyz[3 * i + 2];
      if (inside(p)) {
        mask[i] = 1;
        ++count;
      }
    }
    out.push({ name, region, mask, count });
  }
  return out;
}

// What a stage does to a region, in words for the legend ("x velocity, y held").
export function driveSummary(caseDoc, name) {
  const parts = [];
  for (const stage of caseDoc?.stages ?? []) {
    for (const d of stage.drives ?? []) {
      if (d.region !== name) continue;
      const what = d.mode === 'hold' ? `${d.component} held` : `${d.component} ${d.mode}`;
      if (!parts.includes(what)) parts.push(what);
    }
  }
  return parts.join(', ');
}
