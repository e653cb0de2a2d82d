// Eigen-decomposition of a symmetric 3×3 matrix by cyclic Jacobi rotations, for
// the covariance ellipsoid: P = V diag(λ) Vᵀ, the ellipsoid's semi-axes are
// the columns of V scaled by σ √λ.

/** Returns { values: [λ0, λ1, λ2], vectors: V (rows of a 3×3, columns are eigenvectors) } of symmetric `a`. */
export function symmetricEigen3(a) {
  const m = a.map((r) => r.slice());
  const v = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
  for (let sweep = 0; sweep < 50; ++sweep) {
    const off = m[0][1] ** 2 + m[0][2] ** 2 + m[1][2] ** 2;
    const scale = m[0][0] ** 2 + m[1][1] ** 2 + m[2][2] ** 2;
    if (off <= 1e-30 * scale || off === 0) break;
    for (const [p, q] of [[0, 1], [0, 2], [1, 2]]) {
      if (m[p][q] === 0) continue;
      // Rotation angle that zeroes m[p][q]: tan 2θ = 2 m_pq / (m_qq - m_pp).
      const theta = (m[q][q] - m[p][p]) / (2 * m[p][q]);
      const t = Math.sign(theta || 1) / (Math.abs(theta) + Math.sqrt(theta * theta + 1));
      const c = 1 / Math.sqrt(t * t + 1), s = t * c;
      for (let k = 0; k < 3; ++k) {  // m ← m J (columns p, q)
        const mkp = m[k][p], mkq = m[k][q];
        m[k][p] = c * mkp - s * mkq;
        m[k][q] = s * mkp + c * mkq;
      }
      for (let k = 0; k < 3; ++k) {  // m ← Jᵀ m (rows p, q)
        const mpk = m[p][k], mqk = m[q][k];
        m[p][k] = c * mpk - s * mqk;
        m[q][k] = s * mpk + c * mqk;
      }
      for (let k = 0; k < 3; ++k) {  // V ← V J
        const vkp = v[k][p], vkq = v[k][q];
        v[k][p] = c * vkp - s * vkq;
        v[k][q] = s * vkp + c * vkq;
      }
    }
  }
  return { values: [m[0][0], m[1][1], m[2][2]], vectors: v };
}
