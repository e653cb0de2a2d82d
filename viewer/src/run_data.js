// A run read from one of the examples' CSV files (docs/viewer.md lists the
// columns): numbers by column, the agents found (columns a<k>_x), and the
// per-row facts the page shows. Missing columns are allowed; what the page then
// assumes is listed in `assumptions` and shown to the user.

/** Names of the NMPC statuses in the order of cotrack::NmpcStatus (solve/sqp_rti.hpp). */
export const NMPC_STATUS = ['Ok', 'QpIterationLimit', 'QpInaccurate', 'QpFailed', 'InvalidState', 'InvalidCovariance',
  'InvalidTarget', 'NumericalFailure'];

/** The examples' camera half angle [deg] (examples/common/tuning.hpp), used when a CSV has no a<k>_fov_deg column. */
export const DEFAULT_FOV_DEG = 60;

/** Parses CSV text with a header row of names and numeric cells ("nan" and empty cells read as NaN). */
export function parseCsv(text) {
  const lines = text.split(/\r?\n/).filter((l) => l.trim() !== '');
  if (lines.length < 1) throw new Error('empty CSV');
  const names = lines[0].split(',').map((s) => s.trim());
  const rows = lines.length - 1;
  const columns = new Map(names.map((n) => [n, new Float64Array(rows)]));
  for (let r = 0; r < rows; ++r) {
    const cells = lines[r + 1].split(',');
    if (cells.length !== names.length) throw new Error(`row ${r + 1} has ${cells.length} cells, header ${names.length}`);
    for (let c = 0; c < names.length; ++c) {
      const s = cells[c].trim();
      columns.get(names[c])[r] = s === '' ? NaN : Number(s);
    }
  }
  return { names, rows, columns };
}

/** One run: the columns plus typed accessors for what the page draws. */
export class RunData {
  constructor(text, { fovDeg = DEFAULT_FOV_DEG } = {}) {
    const { names, rows, columns } = parseCsv(text);
    if (!columns.has('t')) throw new Error('CSV has no t column');
    this.names = names;
    this.rows = rows;
    this.columns = columns;
    this.time = columns.get('t');
    this.agents = 0;
    while (columns.has(`a${this.agents}_x`)) ++this.agents;
    this.assumptions = [];
    this.hasTarget = columns.has('target_x');
    if (this.agents > 0 && !this.hasTarget) this.assumptions.push('no target columns: target at the origin (the examples\' static target)');
    this.hasAttitude = this.agents > 0 && columns.has('a0_qw');
    if (this.agents > 0 && !this.hasAttitude) this.assumptions.push('no attitude columns: agents drawn level');
    this.hasFov = this.agents > 0 && columns.has('a0_fov_deg');
    this.fovDeg = fovDeg;
    if (this.agents > 0 && !this.hasFov) this.assumptions.push(`no a<k>_fov_deg column: FOV half angle ${fovDeg}°`);
    this.hasEstimate = columns.has('est_x');
    this.hasCovariance = columns.has('est_P_xx');
    if (this.hasEstimate && !this.hasCovariance && columns.has('trP'))
      this.assumptions.push('no P entries: sphere of equal trace (σ² = tr P / 3)');
    this.hasMeasurements = this.agents > 0 && columns.has('a0_measured');
    // Series of tr P for the timeline's plot: every column that is a trace of P.
    this.traceColumns = names.filter((n) => /^(nmpc_)?trP(_\d+)?$/.test(n));
  }

  /** Value of column `name` at `row`, or `fallback` when the column is absent. */
  value(name, row, fallback = NaN) {
    const c = this.columns.get(name);
    return c ? c[row] : fallback;
  }

  /** Row shown at time `t`: the last row with time ≤ t (the first row before the start). */
  rowAt(t) {
    let lo = 0, hi = this.rows - 1;
    if (!(t >= this.time[0])) return 0;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (this.time[mid] <= t) lo = mid; else hi = mid - 1;
    }
    return lo;
  }

  /** [x, y, z] of columns prefix_x, prefix_y, prefix_z at `row` (null if absent). */
  vec3(prefix, row) {
    if (!this.columns.has(`${prefix}_x`)) return null;
    return [this.value(`${prefix}_x`, row), this.value(`${prefix}_y`, row), this.value(`${prefix}_z`, row)];
  }

  /** True position of the target at `row` [m] (origin when the CSV has none, see assumptions). */
  target(row) { return this.vec3('target', row) ?? [0, 0, 0]; }

  /** Agent k's attitude quaternion [w, x, y, z], body to world (identity when absent). */
  attitude(k, row) {
    if (!this.hasAttitude) return [1, 0, 0, 0];
    return ['qw', 'qx', 'qy', 'qz'].map((c) => this.value(`a${k}_${c}`, row));
  }

  /** Agent k's FOV half angle [deg] (the default where the column is absent or NaN: the team's own cameras). */
  fov(k, row) {
    const v = this.hasFov ? this.value(`a${k}_fov_deg`, row) : NaN;
    return Number.isFinite(v) && v > 0 && v < 90 ? v : this.fovDeg;
  }

  /** True if agent k's camera sees the target at `row` (hard FOV cone). */
  inView(k, row) { return this.value(`a${k}_in_view`, row, 0) > 0.5; }

  /** Agent k's measurement fused during the period of `row`, or null. */
  measurement(k, row) {
    if (!this.hasMeasurements || !(this.value(`a${k}_measured`, row) > 0.5)) return null;
    const z = this.vec3(`a${k}_meas`, row);
    return z && z.every(Number.isFinite) ? z : null;
  }

  /** The filter's position covariance at `row` as a symmetric 3×3 (rows), or null without estimate. */
  covariance(row) {
    if (!this.hasEstimate) return null;
    if (this.hasCovariance) {
      const p = (a, b) => this.value(`est_P_${a}${b}`, row);
      return [[p('x', 'x'), p('x', 'y'), p('x', 'z')], [p('x', 'y'), p('y', 'y'), p('y', 'z')], [p('x', 'z'), p('y', 'z'), p('z', 'z')]];
    }
    const s = this.value('trP', row) / 3;
    return Number.isFinite(s) ? [[s, 0, 0], [0, s, 0], [0, 0, s]] : null;
  }

  /** Name of the NMPC status at `row` ('' when the CSV has no status column). */
  status(row) {
    if (!this.columns.has('status')) return '';
    const s = this.value('status', row);
    return NMPC_STATUS[s] ?? `status ${s}`;
  }
}
