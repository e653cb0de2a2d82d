// The replay page's logic without a browser (node only): the covariance
// ellipsoid's eigen-decomposition (viewer/src/linalg.js) and the CSV reading,
// row lookup and fallbacks (viewer/src/run_data.js).
//
//   node page_logic_test.mjs VIEWER_DIR

import { join, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';

const viewerDir = resolve(process.argv[2] ?? '');
const { symmetricEigen3 } = await import(pathToFileURL(join(viewerDir, 'src', 'linalg.js')).href);
const { RunData, parseCsv } = await import(pathToFileURL(join(viewerDir, 'src', 'run_data.js')).href);

let failures = 0, passes = 0;
function check(ok, what, detail = '') {
  if (ok) ++passes; else ++failures;
  if (!ok || process.env.VERBOSE) console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? `: ${detail}` : ''}`);
}

// A small deterministic generator, so a failure reproduces.
let seed = 12345;
const rand = () => ((seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648) * 2 - 1;

// Eigen-decomposition: V orthonormal, V diag(λ) Vᵀ = P, for random SPD P of very
// different scales (tr P from 1e-6 to 1 m², as in the runs) and a diagonal one.
const cases = [[[2e-4, 0, 0], [0, 1e-4, 0], [0, 0, 3e-6]]];
for (let n = 0; n < 200; ++n) {
  const a = [0, 1, 2].map(() => [rand(), rand(), rand()]);
  const s = 10 ** (-6 * Math.abs(rand()));
  cases.push([0, 1, 2].map((i) => [0, 1, 2].map((j) => s * (a[i][0] * a[j][0] + a[i][1] * a[j][1] + a[i][2] * a[j][2] + (i === j ? 1e-3 : 0)))));
}
let worstRecon = 0, worstOrtho = 0, negative = 0;
for (const P of cases) {
  const { values: l, vectors: V } = symmetricEigen3(P);
  const scale = Math.max(...P.flat().map(Math.abs));
  for (let i = 0; i < 3; ++i)
    for (let j = 0; j < 3; ++j) {
      let r = 0, o = 0;
      for (let k = 0; k < 3; ++k) { r += V[i][k] * l[k] * V[j][k]; o += V[k][i] * V[k][j]; }
      worstRecon = Math.max(worstRecon, Math.abs(r - P[i][j]) / scale);
      worstOrtho = Math.max(worstOrtho, Math.abs(o - (i === j ? 1 : 0)));
    }
  negative += l.some((x) => x < 0) ? 1 : 0;
}
check(worstRecon < 1e-12, 'V diag(λ) Vᵀ reproduces P', `worst relative error ${worstRecon.toExponential(2)}`);
check(worstOrtho < 1e-12, 'V is orthonormal', `worst error ${worstOrtho.toExponential(2)}`);
check(negative === 0, 'eigenvalues of SPD matrices are positive', `${negative} cases with a negative one`);

// CSV reading.
const text = ['t,a0_x,a0_y,a0_z,a0_in_view,a1_x,a1_y,a1_z,a1_in_view,trP,status,est_x,est_y,est_z',
  '0,1,0,2,1,-1,0,2,0,3e-4,0,0,0,0', '0.05,1.1,0,2,1,-1,0,2,1,2e-4,3,0.1,0,0', '0.1,1.2,0,2,0,-1,0,2,1,nan,1,0.2,0,0'].join('\n');
const run = new RunData(text, { fovDeg: 45 });
check(run.rows === 3 && run.agents === 2, 'rows and agents', `${run.rows}, ${run.agents}`);
check(run.rowAt(-1) === 0 && run.rowAt(0) === 0 && run.rowAt(0.049) === 0 && run.rowAt(0.05) === 1 && run.rowAt(99) === 2,
      'rowAt: the last row with t ≤ T');
check(run.inView(0, 2) === false && run.inView(1, 2) === true, 'in view per agent and row');
check(run.status(1) === 'QpFailed' && run.status(2) === 'QpIterationLimit', 'status names', `${run.status(1)}, ${run.status(2)}`);
check(Number.isNaN(run.value('trP', 2)), '"nan" reads as NaN');
check(run.fov(0, 0) === 45 && run.attitude(0, 0).join() === '1,0,0,0' && run.target(0).join() === '0,0,0',
      'fallbacks: FOV from the option, level attitude, target at the origin');
check(run.assumptions.length === 4, 'every fallback is listed', JSON.stringify(run.assumptions));
const P = run.covariance(1);
check(Math.abs(P[0][0] - 2e-4 / 3) < 1e-18 && P[0][1] === 0, 'no P entries: sphere of equal trace');
let threw = false;
try { parseCsv('t,a\n1,2,3'); } catch { threw = true; }
check(threw, 'a row with the wrong number of cells is rejected');

console.log(`${passes} passed, ${failures} failed`);
process.exit(failures ? 1 : 0);
