// The explorer's widget (anywidget ESM): draws a deployment map, AD/PFD and the AD log map, and in
// "compute" mode integrates the model itself, in the page, with no kernel.
//
// The integrator is a port, operation by operation, of tetherlib/core/stepper.py `deploy` with
// cartesian=True and event_checks=0 (Dormand–Prince 5(4), SciPy's step control, Hairer's initial
// step, terminal events L' = 0 — also a dip below 0 that recovers inside one step — and L = 1
// located on the dense output), of tetherlib/core/equations.py `rhs_cartesian` and
// `cartesian_from_spherical`, of the symmetries of tetherlib/core/grid.py `reduce_grid`, and of the order
// in which NumPy sums the final lengths into the AD (`pairwiseSum`), so that the page's AD is the library's.
// Every constant of the method comes from Python (`method_constants()`, the `method` traitlet);
// the literals left here are the ones written inline in the Python functions ported.

// ---------------------------------------------------------------- the kernel

const pyMin = (a, b) => (b < a ? b : a);   // Python's min/max of two floats (first one kept on ties/NaN)
const pyMax = (a, b) => (b > a ? b : a);

export function makeKernel(M) {
  const { A21, A31, A32, A41, A42, A43, A51, A52, A53, A54, A61, A62, A63, A64, A65,
          B1, B3, B4, B5, B6, E1, E3, E4, E5, E6, E7, SAFETY, MIN_FACTOR, MAX_FACTOR, ERROR_EXPONENT,
          ROOT_ITERATIONS, STOPPED, FULL, FAILED, POLE_COS } = M;
  const [P10, P11, P12, P13] = M.P1, [P30, P31, P32, P33] = M.P3, [P40, P41, P42, P43] = M.P4;
  const [P50, P51, P52, P53] = M.P5, [P60, P61, P62, P63] = M.P6, [P70, P71, P72, P73] = M.P7;
  const k1 = new Float64Array(6), k7 = new Float64Array(6), y = new Float64Array(6);
  const k3 = new Float64Array(6), k4 = new Float64Array(6), k5 = new Float64Array(6);
  const k6 = new Float64Array(6), work = new Float64Array(6), dense = new Float64Array(6);
  const q = new Float64Array(24);   // q[4 i + j]: coefficient j of component i of the continuous extension

  // equations.rhs_cartesian: the pull T̃/L̃ and the three accelerations (the velocities are the state's own);
  // the step loop of `deploy` writes the same expressions out on its scalars.
  function pullOf(x, yy, z, vx, vy, vz, tension, drag) {
    const length = Math.sqrt(x * x + yy * yy + z * z);
    const lengthRate = (x * vx + yy * vy + z * vz) / length;
    return (tension + drag * lengthRate * lengthRate) / length;
  }
  const accelerationX = (pull, x, vy) => 2.0 * vy + 3.0 * x - pull * x;
  const accelerationY = (pull, yy, vx) => -2.0 * vx - pull * yy;
  const accelerationZ = (pull, z) => -z - pull * z;
  function rhs(s, tension, drag, out) {
    const pull = pullOf(s[0], s[1], s[2], s[3], s[4], s[5], tension, drag);
    out[0] = s[3]; out[1] = s[4]; out[2] = s[5];
    out[3] = accelerationX(pull, s[0], s[4]);
    out[4] = accelerationY(pull, s[1], s[3]);
    out[5] = accelerationZ(pull, s[2]);
  }

  // equations.cartesian_from_spherical of (L, L', θ, θ', φ, φ')
  function cartesianFromSpherical(length, lengthRate, pitch, pitchRate, roll, rollRate, out) {
    const cp = Math.cos(pitch), sp = Math.sin(pitch), sr = Math.sin(roll);
    let cr = Math.cos(roll);
    if (Math.abs(cr) < POLE_COS) cr = 0.0;
    const ex = cp * cr, ey = sp * cr, ez = sr;
    const dex = -sp * cr * pitchRate - cp * sr * rollRate;
    const dey = cp * cr * pitchRate - sp * sr * rollRate;
    const dez = cr * rollRate;
    out[0] = length * ex; out[1] = length * ey; out[2] = length * ez;
    out[3] = lengthRate * ex + length * dex; out[4] = lengthRate * ey + length * dey;
    out[5] = lengthRate * ez + length * dez;
  }

  // stepper.initial_step
  function initialStep(s, d, tension, drag, rtol, atol) {
    let d0 = 0.0, d1 = 0.0;
    for (let i = 0; i < 6; i++) {
      const scale = atol + Math.abs(s[i]) * rtol;
      const a = s[i] / scale, b = d[i] / scale;
      d0 += a * a;
      d1 += b * b;
    }
    d0 = Math.sqrt(d0 / 6.0);
    d1 = Math.sqrt(d1 / 6.0);
    const h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    for (let i = 0; i < 6; i++) work[i] = s[i] + h0 * d[i];
    rhs(work, tension, drag, dense);
    let d2 = 0.0;
    for (let i = 0; i < 6; i++) {
      const scale = atol + Math.abs(s[i]) * rtol;
      const c = (dense[i] - d[i]) / scale;
      d2 += c * c;
    }
    d2 = Math.sqrt(d2 / 6.0) / h0;
    const h1 = (d1 <= 1e-15 && d2 <= 1e-15) ? pyMax(1e-6, h0 * 1e-3) : Math.pow(0.01 / pyMax(d1, d2), 1.0 / 5.0);
    return pyMin(100.0 * h0, h1);
  }

  // stepper._dense_coefficients for j = 0..3, into q (component i's four at 4i .. 4i + 3)
  function denseCoefficients(h) {
    for (let i = 0; i < 6; i++) {
      const a = k1[i], c = k3[i], d = k4[i], e = k5[i], f = k6[i], g = k7[i];
      q[4 * i] = h * (P10 * a + P30 * c + P40 * d + P50 * e + P60 * f + P70 * g);
      q[4 * i + 1] = h * (P11 * a + P31 * c + P41 * d + P51 * e + P61 * f + P71 * g);
      q[4 * i + 2] = h * (P12 * a + P32 * c + P42 * d + P52 * e + P62 * f + P72 * g);
      q[4 * i + 3] = h * (P13 * a + P33 * c + P43 * d + P53 * e + P63 * f + P73 * g);
    }
  }
  // stepper._dense_state: the continuous extension at t + σh, into `dense`
  function denseState(sigma) {
    for (let i = 0; i < 6; i++) {
      dense[i] = y[i] + sigma * (q[4 * i] + sigma * (q[4 * i + 1] + sigma * (q[4 * i + 2] + sigma * q[4 * i + 3])));
    }
    return dense;
  }
  // the same on scalars: |r|, a quantity with the sign of L' (r · v) and stepper._rate_slope (d(r · v)/dt)
  const lengthOf3 = (x, yy, z) => Math.sqrt(x * x + yy * yy + z * z);
  const rateOf = (x, yy, z, vx, vy, vz) => x * vx + yy * vy + z * vz;
  const slopeOf = (x, yy, z, vx, vy, vz, ax, ay, az) => vx * vx + vy * vy + vz * vz + x * ax + yy * ay + z * az;
  const lengthOf = s => lengthOf3(s[0], s[1], s[2]);
  // stepper._event_value: which = 0, a quantity with the sign of L'; which = 1, L − 1
  const eventValue = (s, which) => (which === 1 ? lengthOf(s) - 1.0 : rateOf(s[0], s[1], s[2], s[3], s[4], s[5]));

  // stepper._lowest_rate (golden-section search); returns σ and sets lowestValue
  let lowestValue = 0.0;
  function lowestRate() {
    const ratio = 0.6180339887498949;
    let a = 0.0, b = 1.0;
    let c = b - ratio * (b - a), d = a + ratio * (b - a);
    let fc = eventValue(denseState(c), 0);
    let fd = eventValue(denseState(d), 0);
    for (let n = 0; n < 40; n++) {
      if (fc < fd) {
        b = d; d = c; fd = fc;
        c = b - ratio * (b - a);
        fc = eventValue(denseState(c), 0);
      } else {
        a = c; c = d; fc = fd;
        d = a + ratio * (b - a);
        fd = eventValue(denseState(d), 0);
      }
    }
    if (fc < fd) { lowestValue = fc; return c; }
    lowestValue = fd;
    return d;
  }

  // stepper._crossing (Illinois iteration)
  function crossing(which, a, b, gLeft, gRight) {
    let fa = gLeft, fb = gRight, side = 0;
    for (let n = 0; n < ROOT_ITERATIONS; n++) {
      if (fb === 0.0 || b - a <= 4e-16) break;
      let c = (a * fb - b * fa) / (fb - fa);
      if (!(a < c && c < b)) c = 0.5 * (a + b);
      const fc = eventValue(denseState(c), which);
      if (fc === 0.0) return c;
      if ((fc > 0.0) === (fb > 0.0)) {
        b = c; fb = fc;
        if (side === -1) fa *= 0.5;
        side = -1;
      } else {
        a = c; fa = fc;
        if (side === 1) fb *= 0.5;
        side = 1;
      }
    }
    return b;
  }

  // stepper._locate_event; returns σ (2 if no event) and sets eventOutcome
  let eventOutcome = STOPPED;
  function locateEvent(dip, rateNew, excessNew) {
    let bracket = 1.0, rateLow = rateNew, sigma, excess;
    if (dip) { bracket = lowestRate(); rateLow = lowestValue; }
    if (rateLow <= 0.0) {
      sigma = crossing(0, 0.0, bracket, eventValue(y, 0), rateLow);
      excess = eventValue(denseState(sigma), 1);
      if (excess < 0.0) { eventOutcome = STOPPED; return sigma; }
    } else if (excessNew >= 0.0) {
      sigma = 1.0; excess = excessNew;
    } else {
      eventOutcome = STOPPED;
      return 2.0;
    }
    eventOutcome = FULL;
    return crossing(1, 0.0, sigma, eventValue(y, 1), excess);
  }

  const finite = Number.isFinite;
  function store(s, v0, v1, v2, v3, v4, v5) { s[0] = v0; s[1] = v1; s[2] = v2; s[3] = v3; s[4] = v4; s[5] = v5; }

  const result = { finalLength: NaN, outcome: FAILED, accepted: 0, finalTime: 0.0 };

  // stepper.deploy(cartesian=True, event_checks=0, max_step=inf).  `record` (or null) receives
  // record(t, state) at the start, at every accepted step and at the event, and
  // record(t, state, true) for `samples` points of the continuous extension inside each step.
  // The step loop keeps the state and the stages in local scalars (no array is read or written, nothing
  // allocated); they go to the arrays above only for the dense output (an event, or `record`).
  function deploy(lp0, tension, drag, pitch, roll, initialLength, rtol, atol, maxSteps, record, samples) {
    cartesianFromSpherical(initialLength, lp0, pitch, 0.0, roll, 0.0, y);
    rhs(y, tension, drag, k1);
    let t = 0.0;
    if (record) record(t, y, false);
    let h = initialStep(y, k1, tension, drag, rtol, atol);
    let y0 = y[0], y1 = y[1], y2 = y[2], y3 = y[3], y4 = y[4], y5 = y[5];
    let a0 = k1[0], a1 = k1[1], a2 = k1[2], a3 = k1[3], a4 = k1[4], a5 = k1[5];
    let accepted = 0, rejectedLast = false;
    for (let attempt = 0; attempt < maxSteps; attempt++) {
      let length, lengthRate, pull, magnitude, larger, scaled, total;
      if (h <= 10.0 * 2.220446049250313e-16 * pyMax(Math.abs(t), 1e-300) || !finite(h)) break;
      let w0 = y0 + h * A21 * a0, w1 = y1 + h * A21 * a1, w2 = y2 + h * A21 * a2;
      let w3 = y3 + h * A21 * a3, w4 = y4 + h * A21 * a4, w5 = y5 + h * A21 * a5;
      length = Math.sqrt(w0 * w0 + w1 * w1 + w2 * w2);
      lengthRate = (w0 * w3 + w1 * w4 + w2 * w5) / length;
      pull = (tension + drag * lengthRate * lengthRate) / length;
      const b0 = w3, b1 = w4, b2 = w5;
      const b3 = 2.0 * w4 + 3.0 * w0 - pull * w0, b4 = -2.0 * w3 - pull * w1, b5 = -w2 - pull * w2;
      w0 = y0 + h * (A31 * a0 + A32 * b0); w1 = y1 + h * (A31 * a1 + A32 * b1); w2 = y2 + h * (A31 * a2 + A32 * b2);
      w3 = y3 + h * (A31 * a3 + A32 * b3); w4 = y4 + h * (A31 * a4 + A32 * b4); w5 = y5 + h * (A31 * a5 + A32 * b5);
      length = Math.sqrt(w0 * w0 + w1 * w1 + w2 * w2);
      lengthRate = (w0 * w3 + w1 * w4 + w2 * w5) / length;
      pull = (tension + drag * lengthRate * lengthRate) / length;
      const c0 = w3, c1 = w4, c2 = w5;
      const c3 = 2.0 * w4 + 3.0 * w0 - pull * w0, c4 = -2.0 * w3 - pull * w1, c5 = -w2 - pull * w2;
      w0 = y0 + h * (A41 * a0 + A42 * b0 + A43 * c0);
      w1 = y1 + h * (A41 * a1 + A42 * b1 + A43 * c1);
      w2 = y2 + h * (A41 * a2 + A42 * b2 + A43 * c2);
      w3 = y3 + h * (A41 * a3 + A42 * b3 + A43 * c3);
      w4 = y4 + h * (A41 * a4 + A42 * b4 + A43 * c4);
      w5 = y5 + h * (A41 * a5 + A42 * b5 + A43 * c5);
      length = Math.sqrt(w0 * w0 + w1 * w1 + w2 * w2);
      lengthRate = (w0 * w3 + w1 * w4 + w2 * w5) / length;
      pull = (tension + drag * lengthRate * lengthRate) / length;
      const d0 = w3, d1 = w4, d2 = w5;
      const d3 = 2.0 * w4 + 3.0 * w0 - pull * w0, d4 = -2.0 * w3 - pull * w1, d5 = -w2 - pull * w2;
      w0 = y0 + h * (A51 * a0 + A52 * b0 + A53 * c0 + A54 * d0);
      w1 = y1 + h * (A51 * a1 + A52 * b1 + A53 * c1 + A54 * d1);
      w2 = y2 + h * (A51 * a2 + A52 * b2 + A53 * c2 + A54 * d2);
      w3 = y3 + h * (A51 * a3 + A52 * b3 + A53 * c3 + A54 * d3);
      w4 = y4 + h * (A51 * a4 + A52 * b4 + A53 * c4 + A54 * d4);
      w5 = y5 + h * (A51 * a5 + A52 * b5 + A53 * c5 + A54 * d5);
      length = Math.sqrt(w0 * w0 + w1 * w1 + w2 * w2);
      lengthRate = (w0 * w3 + w1 * w4 + w2 * w5) / length;
      pull = (tension + drag * lengthRate * lengthRate) / length;
      const e0 = w3, e1 = w4, e2 = w5;
      const e3 = 2.0 * w4 + 3.0 * w0 - pull * w0, e4 = -2.0 * w3 - pull * w1, e5 = -w2 - pull * w2;
      w0 = y0 + h * (A61 * a0 + A62 * b0 + A63 * c0 + A64 * d0 + A65 * e0);
      w1 = y1 + h * (A61 * a1 + A62 * b1 + A63 * c1 + A64 * d1 + A65 * e1);
      w2 = y2 + h * (A61 * a2 + A62 * b2 + A63 * c2 + A64 * d2 + A65 * e2);
      w3 = y3 + h * (A61 * a3 + A62 * b3 + A63 * c3 + A64 * d3 + A65 * e3);
      w4 = y4 + h * (A61 * a4 + A62 * b4 + A63 * c4 + A64 * d4 + A65 * e4);
      w5 = y5 + h * (A61 * a5 + A62 * b5 + A63 * c5 + A64 * d5 + A65 * e5);
      length = Math.sqrt(w0 * w0 + w1 * w1 + w2 * w2);
      lengthRate = (w0 * w3 + w1 * w4 + w2 * w5) / length;
      pull = (tension + drag * lengthRate * lengthRate) / length;
      const f0 = w3, f1 = w4, f2 = w5;
      const f3 = 2.0 * w4 + 3.0 * w0 - pull * w0, f4 = -2.0 * w3 - pull * w1, f5 = -w2 - pull * w2;
      const n0 = y0 + h * (B1 * a0 + B3 * c0 + B4 * d0 + B5 * e0 + B6 * f0);
      const n1 = y1 + h * (B1 * a1 + B3 * c1 + B4 * d1 + B5 * e1 + B6 * f1);
      const n2 = y2 + h * (B1 * a2 + B3 * c2 + B4 * d2 + B5 * e2 + B6 * f2);
      const n3 = y3 + h * (B1 * a3 + B3 * c3 + B4 * d3 + B5 * e3 + B6 * f3);
      const n4 = y4 + h * (B1 * a4 + B3 * c4 + B4 * d4 + B5 * e4 + B6 * f4);
      const n5 = y5 + h * (B1 * a5 + B3 * c5 + B4 * d5 + B5 * e5 + B6 * f5);
      length = Math.sqrt(n0 * n0 + n1 * n1 + n2 * n2);
      lengthRate = (n0 * n3 + n1 * n4 + n2 * n5) / length;
      pull = (tension + drag * lengthRate * lengthRate) / length;
      const g0 = n3, g1 = n4, g2 = n5;
      const g3 = 2.0 * n4 + 3.0 * n0 - pull * n0, g4 = -2.0 * n3 - pull * n1, g5 = -n2 - pull * n2;
      // the rms norm of the error estimate h Σ E_i k_i, each component over atol + rtol max(|y|, |y_new|)
      magnitude = Math.abs(y0); larger = Math.abs(n0); if (larger > magnitude) magnitude = larger;
      scaled = h * (E1 * a0 + E3 * c0 + E4 * d0 + E5 * e0 + E6 * f0 + E7 * g0) / (atol + rtol * magnitude);
      total = scaled * scaled;
      magnitude = Math.abs(y1); larger = Math.abs(n1); if (larger > magnitude) magnitude = larger;
      scaled = h * (E1 * a1 + E3 * c1 + E4 * d1 + E5 * e1 + E6 * f1 + E7 * g1) / (atol + rtol * magnitude);
      total += scaled * scaled;
      magnitude = Math.abs(y2); larger = Math.abs(n2); if (larger > magnitude) magnitude = larger;
      scaled = h * (E1 * a2 + E3 * c2 + E4 * d2 + E5 * e2 + E6 * f2 + E7 * g2) / (atol + rtol * magnitude);
      total += scaled * scaled;
      magnitude = Math.abs(y3); larger = Math.abs(n3); if (larger > magnitude) magnitude = larger;
      scaled = h * (E1 * a3 + E3 * c3 + E4 * d3 + E5 * e3 + E6 * f3 + E7 * g3) / (atol + rtol * magnitude);
      total += scaled * scaled;
      magnitude = Math.abs(y4); larger = Math.abs(n4); if (larger > magnitude) magnitude = larger;
      scaled = h * (E1 * a4 + E3 * c4 + E4 * d4 + E5 * e4 + E6 * f4 + E7 * g4) / (atol + rtol * magnitude);
      total += scaled * scaled;
      magnitude = Math.abs(y5); larger = Math.abs(n5); if (larger > magnitude) magnitude = larger;
      scaled = h * (E1 * a5 + E3 * c5 + E4 * d5 + E5 * e5 + E6 * f5 + E7 * g5) / (atol + rtol * magnitude);
      total += scaled * scaled;
      const errorNorm = Math.sqrt(total / 6.0);
      if (!(finite(errorNorm) && finite(n0) && finite(n1) && finite(n2) && finite(n3) && finite(n4) && finite(n5) &&
            finite(g3) && finite(g4) && finite(g5))) {   // g0..g2 are n3..n5
        h *= MIN_FACTOR;
        rejectedLast = true;
        continue;
      }
      if (errorNorm >= 1.0) {
        h *= pyMax(MIN_FACTOR, SAFETY * Math.pow(errorNorm, ERROR_EXPONENT));
        rejectedLast = true;
        continue;
      }
      accepted += 1;
      const rateNew = rateOf(n0, n1, n2, n3, n4, n5), excessNew = lengthOf3(n0, n1, n2) - 1.0;
      const dip = rateNew > 0.0 && excessNew < 0.0 && slopeOf(y0, y1, y2, y3, y4, y5, a3, a4, a5) < 0.0 &&
        slopeOf(n0, n1, n2, n3, n4, n5, g3, g4, g5) > 0.0;
      const event = rateNew <= 0.0 || excessNew >= 0.0 || dip;
      let sigmaEvent = 2.0, outcome = STOPPED;
      if (event || (record && samples > 0)) {   // the dense output, from the arrays
        store(y, y0, y1, y2, y3, y4, y5); store(k1, a0, a1, a2, a3, a4, a5); store(k3, c0, c1, c2, c3, c4, c5);
        store(k4, d0, d1, d2, d3, d4, d5); store(k5, e0, e1, e2, e3, e4, e5); store(k6, f0, f1, f2, f3, f4, f5);
        store(k7, g0, g1, g2, g3, g4, g5);
        denseCoefficients(h);
      }
      if (event) {
        sigmaEvent = locateEvent(dip, rateNew, excessNew);
        outcome = eventOutcome;
      }
      if (record && samples > 0) {
        const last = pyMin(sigmaEvent, 1.0);
        for (let j = 1; j <= samples; j++) {
          const sigma = last * j / (samples + 1);
          record(t + sigma * h, denseState(sigma), true);
        }
      }
      if (sigmaEvent <= 1.0) {
        const finalTime = t + sigmaEvent * h;
        const stateEvent = denseState(sigmaEvent);
        result.finalLength = outcome === FULL ? 1.0 : lengthOf(stateEvent);
        result.outcome = outcome; result.accepted = accepted; result.finalTime = finalTime;
        if (record) record(finalTime, stateEvent, false);
        return result;
      }
      t += h;
      y0 = n0; y1 = n1; y2 = n2; y3 = n3; y4 = n4; y5 = n5;
      a0 = g0; a1 = g1; a2 = g2; a3 = g3; a4 = g4; a5 = g5;
      if (record) { store(y, y0, y1, y2, y3, y4, y5); record(t, y, false); }
      let factor;
      if (errorNorm === 0.0) factor = MAX_FACTOR;
      else factor = pyMin(MAX_FACTOR, SAFETY * Math.pow(errorNorm, ERROR_EXPONENT));
      if (rejectedLast) factor = pyMin(1.0, factor);
      rejectedLast = false;
      h = h * factor;
    }
    result.finalLength = NaN; result.outcome = FAILED; result.accepted = accepted; result.finalTime = t;
    return result;
  }

  return { deploy, STOPPED, FULL, FAILED };
}

// grid.attitude_angles: np.linspace(-90, 90, 2 count + 1), count = round(90 / step)
export function attitudeAngles(stepDeg) {
  const count = Math.round(90.0 / stepDeg), n = 2 * count + 1, step = 180.0 / (n - 1);
  const angles = new Float64Array(n);
  for (let i = 0; i < n; i++) angles[i] = i * step + -90.0;
  angles[n - 1] = 90.0;
  return angles;
}

// The trajectories a map integrates, with the symmetries of grid.reduce_grid: only φ₀ ≥ 0 and θ₀ ≠ −90°,
// task t at row i = 1 + ⌊t / m⌋ (θ₀) and column j = (n − 1)/2 + t mod m (φ₀ ≥ 0), m = (n + 1)/2: row-major.
export const taskCount = n => (n - 1) * ((n + 1) / 2);

// Tasks first .. first + count − 1 of the map of (lp0, tension) at stepDeg, into `out` (or new arrays) from
// `offset`: {finalLength, outcome, steps}.  The in-thread map and every worker run this same function.
export function integrateTasks(kernel, lp0, tension, stepDeg, settings, first, count, out = null, offset = 0) {
  const { rtol, atol, initialLength, maxSteps, drag } = settings;
  const angles = attitudeAngles(stepDeg), n = angles.length, m = (n + 1) / 2;
  const result = out || { finalLength: new Float64Array(count), outcome: new Int8Array(count), steps: new Int32Array(count) };
  const { finalLength, outcome, steps } = result;
  for (let t = first; t < first + count; t++) {
    const pitch = angles[1 + Math.floor(t / m)] * (Math.PI / 180.0), roll = angles[(n - 1) / 2 + (t % m)] * (Math.PI / 180.0);
    const r = kernel.deploy(lp0, tension, drag, pitch, roll, initialLength, rtol, atol, maxSteps, null, 0);
    const k = offset + t - first;
    finalLength[k] = r.finalLength; outcome[k] = r.outcome; steps[k] = r.accepted;
  }
  return result;
}

// maps.deployment_map from the tasks' results (`tasks`: {finalLength, outcome, steps} of every task in
// order): row −90° copies row +90° and column −φ₀ column φ₀.  Rows θ₀, columns φ₀, row-major.
export function assembleMap(kernel, lp0, tension, stepDeg, tasks) {
  const angles = attitudeAngles(stepDeg), n = angles.length, m = (n + 1) / 2;
  const finalLength = new Float64Array(n * n), outcome = new Int8Array(n * n), steps = new Int32Array(n * n);
  for (let i = 0; i < n; i++) {
    const row = (i === 0 ? n - 2 : i - 1) * m;   // the task row of θ₀ (−90° is +90°'s)
    for (let j = 0; j < n; j++) {
      const t = row + (j < (n - 1) / 2 ? (n - 1) / 2 - j : j - (n - 1) / 2), k = i * n + j;
      finalLength[k] = tasks.finalLength[t]; outcome[k] = tasks.outcome[t]; steps[k] = tasks.steps[t];
    }
  }
  let full = 0, failed = 0, worst = -1, best = -1;
  for (let k = 0; k < n * n; k++) {
    if (outcome[k] === kernel.FULL) full += 1;
    if (outcome[k] === kernel.FAILED) { failed += 1; continue; }
    if (worst < 0 || finalLength[k] < finalLength[worst]) worst = k;
    if (best < 0 || finalLength[k] > finalLength[best]) best = k;
  }
  const ip = k => (k < 0 ? null : { pitchDeg: angles[Math.floor(k / n)], rollDeg: angles[k % n], finalLength: finalLength[k] });
  return {
    lp0, tension, stepDeg, n, angles, finalLength, outcome, steps, trajectories: taskCount(n),
    ad: failed ? NaN : averageDeployment(finalLength), pfd: failed ? NaN : 100.0 * full / (n * n), failed,
    worst: ip(worst), best: ip(best), extremes: mapExtremes(finalLength, outcome, angles, kernel.FAILED),
  };
}

// maps.deployment_map in this thread.
export function deploymentMap(kernel, lp0, tension, stepDeg, settings) {
  const count = taskCount(attitudeAngles(stepDeg).length);
  return assembleMap(kernel, lp0, tension, stepDeg, integrateTasks(kernel, lp0, tension, stepDeg, settings, 0, count));
}

// ---------------------------------------------------------------- the map over Web Workers

// A worker's script: this module's kernel and integrateTasks (their own source text, so it works wherever
// the module came from: a file of the book, or a blob or data URL in JupyterLab), answering
// {first, count, lp0, ...} with the tasks' results {first, count, finalLength, outcome, steps}.
function workerScript() {
  const main = () => {
    let kernel = null;
    self.onmessage = ({ data }) => {
      if (data.method) { kernel = makeKernel(data.method); return; }
      const { first, count, lp0, tension, stepDeg, settings } = data;
      const r = integrateTasks(kernel, lp0, tension, stepDeg, settings, first, count);
      if (data.warm) return;   // a warm-up: nothing to answer
      self.postMessage({ first, count, ...r }, [r.finalLength.buffer, r.outcome.buffer, r.steps.buffer]);
    };
  };
  return [`const pyMin = ${pyMin}, pyMax = ${pyMax};`, `${attitudeAngles}`, `${makeKernel}`, `${integrateTasks}`,
          `(${main})();`].join("\n");
}

// The largest number of workers a map is split over (more cores than this gain little on one map).
export const MAX_WORKERS = 8;
// The IP step of the warm-up map each worker integrates once, after the pool's first map (2628 trajectories).
export const WARM_UP_STEP = 2.5;

// A pool of `size` workers (default: the cores the browser reports, at most MAX_WORKERS), started once and
// kept, for maps of the method `method`.  pool.map(lp0, tension, stepDeg, settings) resolves to the map
// deploymentMap gives, bit for bit: each task is integrated by the same code on its own, and the results
// are put back in task order.  The tasks go out in chunks, the next to whichever worker is free; maps asked
// for while one is computed wait their turn.  Where workers cannot be made (no Worker, a page that forbids
// blob workers) or one fails, maps are computed in this thread (pool.workers then says 0).  Returns null
// where there is no Worker at all.
export function makePool(method, size = 0) {
  if (typeof Worker === "undefined" || typeof Blob === "undefined" || typeof URL === "undefined") return null;
  const cores = (typeof navigator !== "undefined" && navigator.hardwareConcurrency) || 1;
  const count = Math.max(1, Math.min(MAX_WORKERS, size || cores));
  const kernel = makeKernel(method);
  let workers = [], url = null, current = null;
  const queue = [];
  try {
    url = URL.createObjectURL(new Blob([workerScript()], { type: "text/javascript" }));
    for (let w = 0; w < count; w++) {
      const worker = new Worker(url);
      worker.postMessage({ method });
      workers.push(worker);
    }
  } catch (error) {
    for (const worker of workers) worker.terminate();
    workers = [];
  }
  const inThread = c => c.resolve(deploymentMap(kernel, c.lp0, c.tension, c.stepDeg, c.settings));
  function begin() {   // the next map of the queue, if none is in flight
    if (current || !queue.length) return;
    current = queue.shift();
    for (const worker of workers) if (current.next < current.total) send(worker, current);
  }
  function send(worker, c) {
    const first = c.next, chunk = Math.min(c.chunk, c.total - first);
    c.next += chunk;
    worker.postMessage({ first, count: chunk, lp0: c.lp0, tension: c.tension, stepDeg: c.stepDeg, settings: c.settings });
  }
  // After the first map, while the page is idle: each worker integrates WARM_UP tasks of that map's pair on
  // its own, answering nothing, so that its JavaScript engine has optimised the kernel before the next map
  // is asked for (a worker's first thousands of trajectories run several times slower).
  let warmed = false;
  function warmUp(c) {
    warmed = true;
    if (queue.length) return;   // a map is waiting: no time for it
    const total = taskCount(attitudeAngles(WARM_UP_STEP).length);
    for (const worker of workers) {
      worker.postMessage({ warm: true, first: 0, count: total, lp0: c.lp0, tension: c.tension, stepDeg: WARM_UP_STEP,
                           settings: c.settings });
    }
  }
  function fallBack() {   // a worker failed: no more workers; the maps in flight and waiting are computed here
    for (const worker of workers) worker.terminate();
    workers = [];
    const left = current ? [current, ...queue] : [...queue];
    current = null;
    queue.length = 0;
    for (const c of left) inThread(c);
  }
  for (const worker of workers) {
    worker.onerror = event => { event.preventDefault(); fallBack(); };
    worker.onmessageerror = fallBack;
    worker.onmessage = ({ data }) => {
      const c = current;
      if (!c || !workers.length) return;
      c.tasks.finalLength.set(data.finalLength, data.first);
      c.tasks.outcome.set(data.outcome, data.first);
      c.tasks.steps.set(data.steps, data.first);
      c.done += data.count;
      if (c.next < c.total) send(worker, c);
      else if (c.done === c.total) {
        current = null;
        c.resolve(assembleMap(kernel, c.lp0, c.tension, c.stepDeg, c.tasks));
        if (!warmed) warmUp(c);
        begin();
      }
    };
  }
  return {
    get workers() { return workers.length; },
    map(lp0, tension, stepDeg, settings) {
      return new Promise(resolve => {
        const total = taskCount(attitudeAngles(stepDeg).length);
        const c = { lp0, tension, stepDeg, settings: { ...settings }, total, next: 0, done: 0, resolve };
        if (!workers.length) { inThread(c); return; }
        c.tasks = { finalLength: new Float64Array(total), outcome: new Int8Array(total), steps: new Int32Array(total) };
        // about eight chunks a worker, so that one slowed by other work leaves its share to the others
        c.chunk = Math.max(1, Math.ceil(total / (8 * workers.length)));
        queue.push(c);
        begin();
      });
    },
    terminate() {
      for (const worker of workers) worker.terminate();
      workers = [];
      if (url) URL.revokeObjectURL(url);
    },
  };
}

// One pool per method for every explorer of the page (made at the first map).
const pools = new Map();
export function sharedPool(method) {
  const key = JSON.stringify(method);
  if (!pools.has(key)) pools.set(key, makePool(method));
  return pools.get(key);
}

// NumPy's pairwise summation of float64 values (numpy/_core/src/umath/loops_utils.h.src, `pairwise_sum`,
// blocks of 128 summed by 8 accumulators), which `np.mean` applies to a contiguous array: the n values
// from a[start] summed in NumPy's order, so that the same values give the same sum to the last bit.
export function pairwiseSum(a, start, n) {
  if (n < 8) {
    let res = 0.0;
    for (let i = 0; i < n; i++) res += a[start + i];
    return res;
  }
  if (n <= 128) {
    let r0 = a[start], r1 = a[start + 1], r2 = a[start + 2], r3 = a[start + 3];
    let r4 = a[start + 4], r5 = a[start + 5], r6 = a[start + 6], r7 = a[start + 7];
    let i = 8;
    for (; i < n - (n % 8); i += 8) {
      const b = start + i;
      r0 += a[b]; r1 += a[b + 1]; r2 += a[b + 2]; r3 += a[b + 3];
      r4 += a[b + 4]; r5 += a[b + 5]; r6 += a[b + 6]; r7 += a[b + 7];
    }
    let res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7));
    for (; i < n; i++) res += a[start + i];
    return res;
  }
  let n2 = Math.floor(n / 2);
  n2 -= n2 % 8;
  return pairwiseSum(a, start, n2) + pairwiseSum(a, start + n2, n - n2);
}

// maps.DeploymentMap.average_deployment: 100 · np.mean(final_length), the sum starting from NumPy's 0.
export const averageDeployment = finalLength =>
  100.0 * ((0.0 + pairwiseSum(finalLength, 0, finalLength.length)) / finalLength.length);

// explorer.extremes: the worst and best IP with ties counted.  IPs within `tolerance` of the smallest
// (largest) final length share the worst (best); the one shown is the tied IP closest to the local
// vertical (largest cos θ₀ cos φ₀), then the larger θ₀, then the larger φ₀.  Failed runs take no part.
export function mapExtremes(finalLength, outcome, angles, failedCode, tolerance = 1e-9) {
  const n = angles.length;
  let low = Infinity, high = -Infinity, ok = 0;
  for (let k = 0; k < n * n; k++) {
    if (outcome[k] === failedCode) continue;
    ok += 1;
    low = pyMin(low, finalLength[k]); high = pyMax(high, finalLength[k]);
  }
  if (!ok) return { worst: null, best: null, all_equal: false };
  const cosines = Array.from(angles, a => Math.cos(a * (Math.PI / 180.0)));
  const pick = value => {
    let count = 0, chosen = -1, chosenKey = null;
    for (let k = 0; k < n * n; k++) {
      if (outcome[k] === failedCode || !(Math.abs(finalLength[k] - value) <= tolerance)) continue;
      count += 1;
      const i = Math.floor(k / n), j = k % n, key = [cosines[i] * cosines[j], angles[i], angles[j]];
      const better = chosen < 0 || key[0] > chosenKey[0] || (key[0] === chosenKey[0] &&
        (key[1] > chosenKey[1] || (key[1] === chosenKey[1] && key[2] > chosenKey[2])));
      if (better) { chosen = k; chosenKey = key; }
    }
    return { final_length: value, count, pitch_deg: angles[Math.floor(chosen / n)], roll_deg: angles[chosen % n] };
  };
  return { worst: pick(low), best: pick(high), all_equal: ok === n * n && high - low <= tolerance };
}

// One run with its history: t̃, L̃, θ (unwrapped), φ and the tip's (x, y, z) in the orbital frame.
export function trajectory(kernel, lp0, tension, pitchDeg, rollDeg, settings, samples = 8) {
  const { rtol, atol, initialLength, maxSteps, drag } = settings;
  const out = { time: [], length: [], pitchDeg: [], rollDeg: [], x: [], y: [], z: [], step: [] };
  let turns = 0, previous = null;
  const record = (t, s, inside) => {
    const inPlane = Math.sqrt(s[0] * s[0] + s[1] * s[1]);
    let pitch = Math.atan2(s[1], s[0]);
    if (previous !== null) {
      while (pitch + turns - previous > Math.PI) turns -= 2 * Math.PI;
      while (pitch + turns - previous < -Math.PI) turns += 2 * Math.PI;
    }
    previous = pitch + turns;
    out.time.push(t); out.length.push(Math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]));
    out.pitchDeg.push(previous * 180 / Math.PI); out.rollDeg.push(Math.atan2(s[2], inPlane) * 180 / Math.PI);
    out.x.push(s[0]); out.y.push(s[1]); out.z.push(s[2]); out.step.push(!inside);
  };
  const r = kernel.deploy(lp0, tension, drag, pitchDeg * (Math.PI / 180.0), rollDeg * (Math.PI / 180.0),
                          initialLength, rtol, atol, maxSteps, record, samples);
  return Object.assign(out, { finalLength: r.finalLength, outcome: r.outcome, steps: r.accepted,
                              finalTime: r.finalTime, lp0, tension, pitch0Deg: pitchDeg, roll0Deg: rollDeg });
}

// Eq. (7) both ways, operation by operation as tetherlib.parameters (orbital_rate, to_nondimensional,
// to_dimensional), with the library's μ and R_e (the `physics` traitlet): the same bits as Python's.
export function orbitalRate(physics, altitudeM) {
  const radius = physics.earthRadius + altitudeM;
  return Math.sqrt(physics.mu / radius) / radius;
}
export function toNondimensional(physics, altitudeM, lengthM, tensionN, massKg, speedMps) {
  const omega = orbitalRate(physics, altitudeM);
  return [speedMps / (omega * lengthM), (tensionN / massKg) / (lengthM * omega * omega)];
}
// (T₀ in N, L̇₀ in m/s) of a pair for the mission's h, L_f, m̄
export function toDimensional(physics, lp0, tension, altitudeM, lengthM, massKg) {
  const omega = orbitalRate(physics, altitudeM);
  return [tension * massKg * lengthM * (omega * omega), lp0 * omega * lengthM];
}

// ---------------------------------------------------------------- drawing

const GRAYS = ["#000000", "#333333", "#666666", "#999999", "#cccccc", "#ffffff"];
const LABELS = ["[0, 10)", "[10, 25)", "[25, 50)", "[50, 75)", "[75, 100)", "100"];
const LP = "L\u0303\u2032\u2080", TT = "T\u0303\u2080";   // L̃′₀, T̃₀
const LF = "L<sub>f</sub>";   // the tether length (in HTML: Unicode has no subscript f)
const FAILED_RGB = [214, 39, 40];

function decode(b64) {
  const raw = atob(b64 || "");
  const out = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i);
  return out;
}
// shade 0–5 of a final length in % (plotting.deployment_shade), −1 for a failed run
function shadeOfLength(length, full, failed) {
  if (failed) return -1;
  if (full) return 5;
  const p = 100 * length;
  return p < 10 ? 0 : p < 25 ? 1 : p < 50 ? 2 : p < 75 ? 3 : 4;
}

// Canvases are drawn in fixed logical units (`canvas.logical`, which the layout below and the mapping of a
// click use) on a backing store of the size the canvas is shown at (`canvas.shownWidth`, CSS px, which a
// resize observer keeps, so that drawing never forces a layout) times the device's pixel ratio: cells,
// lines and text are sharp on any screen.  `canvas.redraw` repeats its last drawing when either changes.
function makeCanvas(width, height, className, style, title = "") {
  const canvas = el("canvas", { width, height, className, title }, style);
  canvas.logical = { width, height };
  canvas.style.aspectRatio = `${width} / ${height}`;   // the shown shape is the logical one, whatever the backing store
  return canvas;
}
function prepare(canvas) {
  const { width: W, height: H } = canvas.logical;
  const shown = canvas.shownWidth > 0 ? canvas.shownWidth : W;
  const scale = shown / W * (window.devicePixelRatio || 1);
  const bw = Math.max(1, Math.round(W * scale)), bh = Math.max(1, Math.round(H * scale));
  if (canvas.width !== bw) canvas.width = bw;
  if (canvas.height !== bh) canvas.height = bh;
  const ctx = canvas.getContext("2d");
  ctx.setTransform(bw / W, 0, 0, bh / H, 0, 0);
  return { ctx, W, H };
}
// (logical x, y) of a pointer event over a canvas
function pointerAt(canvas, event) {
  const rect = canvas.getBoundingClientRect();
  return [(event.clientX - rect.left) * canvas.logical.width / rect.width,
          (event.clientY - rect.top) * canvas.logical.height / rect.height];
}

function blit(ctx, cols, rows, shadeAt, x, y, w, h) {
  if (!cols || !rows) return;
  const off = document.createElement("canvas"); off.width = cols; off.height = rows;
  const octx = off.getContext("2d"), image = octx.createImageData(cols, rows);
  for (let i = 0; i < rows; i++) for (let j = 0; j < cols; j++) {
    const s = shadeAt(i * cols + j), p = 4 * ((rows - 1 - i) * cols + j);
    const level = s < 0 ? FAILED_RGB : [51 * s, 51 * s, 51 * s];
    image.data[p] = level[0]; image.data[p + 1] = level[1]; image.data[p + 2] = level[2]; image.data[p + 3] = 255;
  }
  octx.putImageData(image, 0, 0);
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(off, x, y, w, h);
}
const fmt = (x, digits) => (Number.isFinite(x) ? x.toFixed(digits) : "n/a");
const BOX = { left: 44, bottom: 34, top: 8, right: 8 };

function axesFrame(W, H) {
  return { x: BOX.left, y: BOX.top, w: W - BOX.left - BOX.right, h: H - BOX.top - BOX.bottom };
}
function labels(ctx, W, H, f, xlabel, ylabel) {
  ctx.fillStyle = "#000"; ctx.font = "11px sans-serif"; ctx.textAlign = "center";
  ctx.fillText(xlabel, f.x + f.w / 2, H - 4);
  ctx.save(); ctx.translate(11, f.y + f.h / 2); ctx.rotate(-Math.PI / 2); ctx.fillText(ylabel, 0, 0); ctx.restore();
}

function drawAttitudeMap(canvas, n, shadeAt, selected) {
  canvas.redraw = () => drawAttitudeMap(canvas, n, shadeAt, selected);
  const { ctx, W, H } = prepare(canvas), f = axesFrame(W, H);
  ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, W, H);
  blit(ctx, n, n, shadeAt, f.x, f.y, f.w, f.h);
  ctx.strokeStyle = "#444"; ctx.lineWidth = 1; ctx.strokeRect(f.x, f.y, f.w, f.h);
  ctx.fillStyle = "#000"; ctx.font = "11px sans-serif";
  for (const deg of [-90, -45, 0, 45, 90]) {
    const u = (deg + 90) / 180;
    ctx.textAlign = "center"; ctx.fillText(String(deg), f.x + u * f.w, H - BOX.bottom + 14);
    ctx.textAlign = "right"; ctx.fillText(String(deg), f.x - 4, f.y + (1 - u) * f.h + 4);
  }
  labels(ctx, W, H, f, "initial roll \u03c6\u2080 (deg)", "initial pitch \u03b8\u2080 (deg)");
  if (selected) {
    const cw = f.w / n, ch = f.h / n;
    ctx.strokeStyle = "#d62728"; ctx.lineWidth = 2;
    ctx.strokeRect(f.x + selected[1] * cw, f.y + (n - 1 - selected[0]) * ch, cw, ch); ctx.lineWidth = 1;
  }
}

function drawLogMap(canvas, shades, nl, nt, range, point) {
  canvas.redraw = () => drawLogMap(canvas, shades, nl, nt, range, point);
  const { ctx, W, H } = prepare(canvas), f = axesFrame(W, H);
  ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, W, H);
  blit(ctx, nl, nt, k => shades[k], f.x, f.y, f.w, f.h);
  const lx = Math.log10(range[0]), ux = Math.log10(range[1]), ly = Math.log10(range[2]), uy = Math.log10(range[3]);
  const X = v => f.x + (Math.log10(v) - lx) / (ux - lx) * f.w;
  const Y = v => f.y + f.h - (Math.log10(v) - ly) / (uy - ly) * f.h;
  ctx.strokeStyle = "#444"; ctx.lineWidth = 1; ctx.strokeRect(f.x, f.y, f.w, f.h);
  ctx.fillStyle = "#000"; ctx.font = "11px sans-serif"; ctx.textAlign = "center";
  for (const v of [range[0], 1, 10, range[1]]) ctx.fillText(String(v), X(v), H - BOX.bottom + 14);
  ctx.textAlign = "right";
  for (const v of [range[2], 1, 10, 100, range[3]]) ctx.fillText(String(v), f.x - 4, Y(v) + 4);
  labels(ctx, W, H, f, LP, TT);
  ctx.strokeStyle = "#d62728"; ctx.lineWidth = 2; ctx.beginPath();
  ctx.arc(X(point[0]), Y(point[1]), 5, 0, 2 * Math.PI); ctx.stroke(); ctx.lineWidth = 1;
}

// The magnifier: a k × k window of the map's IPs, rows i0 .. i0 + k − 1 (θ₀, highest on top) and columns
// j0 .. j0 + k − 1 (φ₀), `cell` CSS px a cell (its canvas is shown at its logical size), each cell labelled
// with its final length in % of L_f and the axes with θ₀ and φ₀: cells a finger can tap.
const MAG = { left: 40, top: 4, right: 4, bottom: 22 };
function magnifierSize(k, cell) {
  return { width: MAG.left + k * cell + MAG.right, height: MAG.top + k * cell + MAG.bottom };
}
function drawMagnifier(canvas, m, window_, shadeAt, selected) {
  canvas.redraw = () => drawMagnifier(canvas, m, window_, shadeAt, selected);
  const { ctx, W, H } = prepare(canvas), { i0, j0, k, cell } = window_;
  ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, W, H);
  ctx.font = "11px sans-serif"; ctx.textAlign = "center";
  for (let r = 0; r < k; r++) {
    const i = i0 + k - 1 - r;
    for (let c = 0; c < k; c++) {
      const j = j0 + c, index = i * m.n + j, shade = shadeAt(index), x = MAG.left + c * cell, y = MAG.top + r * cell;
      ctx.fillStyle = shade < 0 ? `rgb(${FAILED_RGB})` : GRAYS[shade];
      ctx.fillRect(x, y, cell, cell);
      ctx.fillStyle = shade >= 0 && shade <= 2 ? "#fff" : "#000";
      const length = m.finalLength[index];
      ctx.fillText(shade < 0 ? "\u00d7" : String(Math.round(100 * length)), x + cell / 2, y + cell / 2 + 4);
    }
  }
  ctx.strokeStyle = "#888"; ctx.lineWidth = 1;
  for (let c = 0; c <= k; c++) {
    ctx.beginPath(); ctx.moveTo(MAG.left + c * cell, MAG.top); ctx.lineTo(MAG.left + c * cell, MAG.top + k * cell); ctx.stroke();
    ctx.beginPath(); ctx.moveTo(MAG.left, MAG.top + c * cell); ctx.lineTo(MAG.left + k * cell, MAG.top + c * cell); ctx.stroke();
  }
  ctx.fillStyle = "#000"; ctx.font = "10px sans-serif";
  for (let r = 0; r < k; r++) {
    ctx.textAlign = "right";
    ctx.fillText(`${+m.angles[i0 + k - 1 - r].toFixed(2)}\u00b0`, MAG.left - 3, MAG.top + r * cell + cell / 2 + 3);
  }
  ctx.textAlign = "center";
  for (let c = 0; c < k; c++) ctx.fillText(`${+m.angles[j0 + c].toFixed(2)}\u00b0`, MAG.left + c * cell + cell / 2, H - 8);
  if (selected) {
    const [i, j] = selected, r = i0 + k - 1 - i, c = j - j0;
    if (r >= 0 && r < k && c >= 0 && c < k) {
      ctx.strokeStyle = "#d62728"; ctx.lineWidth = 3;
      ctx.strokeRect(MAG.left + c * cell + 1.5, MAG.top + r * cell + 1.5, cell - 3, cell - 3); ctx.lineWidth = 1;
    }
  }
}

function niceTicks(lo, hi) {
  const span = hi - lo || 1, raw = span / 4, mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map(m => m * mag).find(s => s >= raw);
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) ticks.push(Math.abs(v) < 1e-12 ? 0 : v);
  return ticks;
}
function tickText(v) { return Math.abs(v) >= 1000 || (Math.abs(v) < 0.01 && v !== 0) ? v.toExponential(0) : String(+v.toPrecision(4)); }

// Lines in a box: series = [{x, y, color, label}], the terminal event marked on each; equal = same scale.
function drawLines(ctx, f, series, xlabel, ylabel, equal) {
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const s of series) for (let i = 0; i < s.x.length; i++) {
    x0 = Math.min(x0, s.x[i]); x1 = Math.max(x1, s.x[i]); y0 = Math.min(y0, s.y[i]); y1 = Math.max(y1, s.y[i]);
  }
  if (!(x1 > x0)) { x0 -= 1; x1 += 1; }
  if (!(y1 > y0)) { y0 -= 1; y1 += 1; }
  const pad = 0.05 * (y1 - y0); y0 -= pad; y1 += pad;
  if (equal) {
    const scale = Math.max((x1 - x0) / f.w, (y1 - y0) / f.h), cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    x0 = cx - scale * f.w / 2; x1 = cx + scale * f.w / 2; y0 = cy - scale * f.h / 2; y1 = cy + scale * f.h / 2;
  }
  const X = v => f.x + (v - x0) / (x1 - x0) * f.w, Y = v => f.y + f.h - (v - y0) / (y1 - y0) * f.h;
  ctx.strokeStyle = "#444"; ctx.lineWidth = 1; ctx.strokeRect(f.x, f.y, f.w, f.h);
  ctx.fillStyle = "#000"; ctx.font = "10px sans-serif";
  ctx.textAlign = "center";
  for (const v of niceTicks(x0, x1)) ctx.fillText(tickText(v), X(v), f.y + f.h + 12);
  ctx.textAlign = "right";
  for (const v of niceTicks(y0, y1)) ctx.fillText(tickText(v), f.x - 3, Y(v) + 3);
  ctx.textAlign = "center"; ctx.font = "11px sans-serif";
  ctx.fillText(xlabel, f.x + f.w / 2, f.y + f.h + 26);
  ctx.save(); ctx.translate(f.x - 32, f.y + f.h / 2); ctx.rotate(-Math.PI / 2); ctx.fillText(ylabel, 0, 0); ctx.restore();
  ctx.save(); ctx.beginPath(); ctx.rect(f.x, f.y, f.w, f.h); ctx.clip();
  series.forEach((s, k) => {
    ctx.strokeStyle = s.color; ctx.lineWidth = 1.5; ctx.beginPath();
    for (let i = 0; i < s.x.length; i++) (i ? ctx.lineTo : ctx.moveTo).call(ctx, X(s.x[i]), Y(s.y[i]));
    ctx.stroke();
    const last = s.x.length - 1;
    ctx.fillStyle = s.color; ctx.beginPath(); ctx.arc(X(s.x[last]), Y(s.y[last]), 4, 0, 2 * Math.PI); ctx.fill();
    if (s.label) { ctx.textAlign = "left"; ctx.fillText(s.label, f.x + 4 + 60 * k, f.y + 12); }
  });
  ctx.restore();
}

function drawTrajectory(canvas, run) {
  canvas.redraw = () => drawTrajectory(canvas, run);
  const { ctx, W, H } = prepare(canvas);
  ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, W, H);
  const panelH = (H - 20) / 3 - 34;
  const boxes = [0, 1, 2].map(k => ({ x: 46, y: 8 + k * (panelH + 34), w: W - 56, h: panelH }));
  drawLines(ctx, boxes[0], [{ x: run.time, y: run.length, color: "#000" }], "", "L\u0303", false);
  drawLines(ctx, boxes[1], [{ x: run.time, y: run.pitchDeg, color: "#1f77b4" }], "", "\u03b8 (deg)", false);
  drawLines(ctx, boxes[2], [{ x: run.time, y: run.rollDeg, color: "#2ca02c" }], "t\u0303 = t\u03a9", "\u03c6 (deg)", false);
}

function drawPath(canvas, run) {
  canvas.redraw = () => drawPath(canvas, run);
  const { ctx, W, H } = prepare(canvas);
  ctx.fillStyle = "#ffffff"; ctx.fillRect(0, 0, W, H);
  const half = (W - 30) / 2;
  drawLines(ctx, { x: 44, y: 8, w: half - 44, h: H - 50 }, [{ x: run.y, y: run.x, color: "#000" }],
            "along track y\u0303", "local vertical x\u0303", true);
  drawLines(ctx, { x: half + 60, y: 8, w: half - 44, h: H - 50 }, [{ x: run.z, y: run.x, color: "#000" }],
            "orbit normal z\u0303", "", true);
}


// ---------------------------------------------------------------- the widget

function el(tag, attributes = {}, style = "") {
  const node = document.createElement(tag);
  Object.assign(node, attributes);
  if (style) node.style.cssText = style;
  return node;
}

// Float64Array / Int8Array <-> base64 (the map traits `final_length_b64`, `outcome_b64`)
function fromBase64(b64, Type) {
  const raw = decode(b64);
  return new Type(raw.buffer, 0, raw.length / Type.BYTES_PER_ELEMENT);
}

const show = v => String(v);                         // a pair: every digit of the value computed
const show6 = v => String(+v.toPrecision(6));        // derived quantities (Eq. 7 both ways)
const scientific = v => {   // 6 significant digits as m × 10^e (HTML)
  const [mantissa, exponent] = v.toExponential(5).split("e");
  return `${+mantissa} \u00d7 10<sup>${+exponent}</sup>`;
};
const sliderValue = position => +Math.pow(10, position).toPrecision(4);   // a drag sets a 4-digit value

function extremesText(e) {
  if (!e || !e.worst) return "worst and best IP: n/a (failed runs)";
  const ipOf = x => `(\u03b8\u2080, \u03c6\u2080) = (${x.pitch_deg}\u00b0, ${x.roll_deg}\u00b0)`;
  const part = (name, x) => `${name} L\u0303 = ${fmt(x.final_length, 4)} ` +
    (x.count === 1 ? `at ${ipOf(x)}` : `at ${x.count} IPs (tied), shown: ${ipOf(x)}`);
  if (e.all_equal) return `every IP ends at L\u0303 = ${fmt(e.best.final_length, 4)} (all ${e.best.count} tied)`;
  return `${part("worst", e.worst)}; ${part("best", e.best)}`;
}

// The references (printed results, e.g. the paper's Table 1) whose pair is the pair shown to within
// `tolerance` (relative, in both L̃′₀ and T̃₀; explorer.REFERENCE_TOLERANCE), and the text shown beside the
// page's AD and PFD: their printed AD and PFD, with their pair when it is not exactly the one shown.
export function referencesNear(references, lp0, tension, tolerance) {
  const near = (a, b) => Math.abs(a - b) <= tolerance * Math.abs(b);
  return (references || []).filter(r => near(lp0, r.lp0) && near(tension, r.tension));
}
export function referenceText(found, lp0, tension) {
  if (!found.length) return "";
  const printed = found[0];
  const same = found.every(r => r.ad === printed.ad && r.pfd === printed.pfd);
  const label = found.map(r => r.label).join("; ");
  const values = same ? `AD ${printed.ad} %, PFD ${printed.pfd} %`
    : found.map(r => `${r.label}: AD ${r.ad} %, PFD ${r.pfd} %`).join("; ");
  const exact = printed.lp0 === lp0 && printed.tension === tension;
  const where = exact ? "" : ` at its (${LP}, ${TT}) = (${show6(printed.lp0)}, ${show6(printed.tension)})`;
  return `printed in ${label}${where}: ${values}`;
}

function render({ model, el: host }) {
  const root = el("div", { className: "tetherlib-explorer" },
                  "font-family: sans-serif; font-size: 14px; max-width: 820px; box-sizing: border-box;");
  const range = model.get("log_range");
  const controls = el("div", {}, "display: flex; flex-wrap: wrap; gap: 6px 16px; align-items: center;");
  const makePair = (name, label, lo, hi) => {
    const row = el("label", {}, "display: flex; flex-wrap: wrap; align-items: center; gap: 6px; flex: 1 1 300px;");
    const text = el("span", { textContent: label + " =" }, "min-width: 3em;");
    const box = el("input", { type: "number", className: "tl-number-" + name, min: String(lo), max: String(hi),
                              step: "any", title: `${label} in [${lo}, ${hi}]` },
                   "width: 9.5em; min-height: 32px; box-sizing: border-box;");
    const slider = el("input", { type: "range", className: "tl-slider-" + name, min: String(Math.log10(lo)),
                                 max: String(Math.log10(hi)), step: "any",
                                 title: `log slider, ${label} in [${lo}, ${hi}] (a drag sets 4 significant digits)` },
                      "flex: 1 1 120px; min-width: 100px; min-height: 32px;");
    row.append(text, box, slider);
    controls.append(row);
    return { box, slider, lo, hi, label, name };
  };
  const lp0Pair = makePair("lp0", LP, range[0], range[1]);
  const tensionPair = makePair("tension", TT, range[2], range[3]);
  const stepRow = el("label", {}, "display: flex; align-items: center; gap: 6px;");
  const stepSelect = el("select", { className: "tl-step" }, "min-height: 32px;");
  const addStep = value => {
    if ([...stepSelect.options].some(o => parseFloat(o.value) === value)) return;
    stepSelect.append(el("option", { value: String(value), textContent: `${value}\u00b0` }));
  };
  for (const value of model.get("step_choices")) addStep(value);
  stepRow.append(el("span", { textContent: "IP step" }), stepSelect);
  controls.append(stepRow);
  const notice = el("div", { className: "tl-notice", role: "status" }, "font-size: 13px; color: #a0522d; min-height: 1em;");

  // the mission panel: Eq. (7) both ways, with the library's constants (the `physics` traitlet)
  const physics = model.get("physics");
  const dimensional = el("details", { className: "tl-dimensional" }, "margin: 6px 0;");
  dimensional.append(el("summary", { innerHTML: `from a mission: h, ${LF}, T\u2080, m\u0304, L\u0307\u2080 \u2192 Eq. (7)` }));
  const dimRow = el("div", {}, "display: flex; flex-wrap: wrap; gap: 6px 12px; margin-top: 4px;");
  const dimBoxes = {};
  for (const [name, label, factor] of [["altitude_km", "h (km)", 1e3], ["length_km", `${LF} (km)`, 1e3],
                                       ["tension_mN", "T\u2080 (mN)", 1e-3], ["mass_kg", "m\u0304 (kg)", 1],
                                       ["speed_mps", "L\u0307\u2080 (m/s)", 1]]) {
    const item = el("label", {}, "display: flex; align-items: center; gap: 4px;");
    const box = el("input", { type: "number", className: "tl-dim-" + name, step: "any", min: "0",
                              value: String(model.get("dimensional")[name]) },
                   "width: 6.5em; min-height: 32px; box-sizing: border-box;");
    dimBoxes[name] = { box, factor };
    item.append(el("span", { innerHTML: label }), box);
    dimRow.append(item);
  }
  const dimMessage = el("div", { className: "tl-dim-result" }, "font-family: monospace; margin-top: 4px;");
  const dimConstants = el("div", { className: "tl-dim-constants" }, "font-size: 12px; color: #444; margin-top: 4px;");
  dimConstants.innerHTML = `the book's constants: \u03bc = g R<sub>e</sub>\u00b2 = ${scientific(physics.mu)} m\u00b3/s\u00b2 ` +
    `(g = ${physics.standardGravity} m/s\u00b2, R<sub>e</sub> = ${physics.earthRadius / 1e3} km), ` +
    `\u03a9 = \u221a(\u03bc/(R<sub>e</sub> + h)\u00b3)`;
  dimensional.append(dimRow, dimMessage, dimConstants);

  const readout = el("div", {}, "margin: 6px 0; font-family: monospace; display: flex; flex-wrap: wrap; gap: 4px 16px;");
  const ad = el("span", { className: "tl-ad" }), pfd = el("span", { className: "tl-pfd" });
  const paper = el("span", { className: "tl-paper", title: "the printed result whose pair this is" },
                   "font-family: sans-serif; font-size: 12px; color: #1f4e79; align-self: center;");
  const extremes = el("span", { className: "tl-extremes",
                                title: "ties: final lengths within 1e-9; shown: the tied IP closest to the local " +
                                       "vertical, then the larger \u03b8\u2080, then the larger \u03c6\u2080" },
                      "font-size: 12px;");
  const point = el("div", { className: "tl-point" }, "font-size: 12px; color: #444;");
  readout.append(ad, pfd, paper, extremes);
  const canvasStyle = "display: block; width: 100%; height: auto;";
  const figures = el("div", {}, "display: flex; flex-wrap: wrap; align-items: flex-start; gap: 12px; width: 100%;");
  const attitudeBox = el("div", {}, "flex: 1 1 280px; max-width: 400px; min-width: 0;");
  const attitude = makeCanvas(330, 310, "tl-attitude-map", canvasStyle,
                              "click an initial position for its trajectory (on a touch screen: tap to magnify)");
  const magnifier = el("div", { className: "tl-magnifier", hidden: true }, "margin-top: 6px;");
  const magnifierInfo = el("span", { className: "tl-magnifier-info" }, "font-size: 12px;");
  const magnifierClose = el("button", { type: "button", className: "tl-magnifier-close", textContent: "close" },
                            "min-height: 32px; min-width: 48px; margin-left: 8px;");
  const magnifierHead = el("div", {}, "display: flex; align-items: center; justify-content: space-between; gap: 6px;");
  magnifierHead.append(magnifierInfo, magnifierClose);
  const magnifierCanvas = makeCanvas(100, 100, "tl-magnifier-map", "display: block; margin-top: 4px; touch-action: manipulation;");
  magnifier.append(magnifierHead, magnifierCanvas);
  attitudeBox.append(attitude, magnifier);
  const logBox = el("div", {}, "flex: 1 1 280px; max-width: 400px; min-width: 0;");
  const logmap = makeCanvas(330, 310, "tl-log-map", canvasStyle);
  logBox.append(logmap);
  figures.append(attitudeBox, logBox);
  const legend = el("div", {}, "display: flex; flex-wrap: wrap; gap: 4px 10px; font-size: 12px; margin-top: 4px;");
  GRAYS.forEach((g, i) => {
    const item = el("span");
    item.append(el("span", {}, `display:inline-block;width:12px;height:12px;background:${g};border:1px solid #888;vertical-align:middle`),
                document.createTextNode(` ${LABELS[i]} %`));
    legend.append(item);
  });
  const note = el("div", {}, "font-size: 12px; color: #555; margin-top: 4px;");
  note.textContent = "Left: final length over the initial positions (6 shades, white = full deployment; red: failed); " +
    `click a cell for its trajectory (on a touch screen, a tap magnifies the cells around it). ` +
    `Right: AD over (${LP}, ${TT}); red: this pair.`;
  const runInfo = el("div", { className: "tl-trajectory-info" }, "font-family: monospace; font-size: 12px; margin-top: 8px;");
  const runFigures = el("div", {}, "display: none; flex-wrap: wrap; align-items: flex-start; gap: 12px; width: 100%;");
  const history = makeCanvas(330, 360, "tl-trajectory", canvasStyle + "flex: 1 1 280px; max-width: 400px; min-width: 0;");
  const path = makeCanvas(400, 240, "tl-path", canvasStyle + "flex: 1 1 280px; max-width: 480px; min-width: 0;");
  runFigures.append(history, path);
  root.append(controls, notice, dimensional, readout, point, figures, legend, note, runInfo, runFigures);
  host.append(root);

  const logShades = decode(model.get("log_shades_b64"));
  const kernel = makeKernel(model.get("method"));
  const settings = () => ({ rtol: model.get("rtol"), atol: model.get("atol"), initialLength: model.get("initial_length"),
                            maxSteps: model.get("max_steps"), drag: model.get("drag") });
  const byPage = () => model.get("engine") !== "kernel";
  const referenceTolerance = model.get("reference_tolerance");
  let state = { lp0: model.get("lp0"), tension: model.get("tension"), stepDeg: model.get("step_deg") };
  let map = null, timer = null, selected = null, lens = null, pointerType = "mouse";
  addStep(state.stepDeg);

  // Every canvas is redrawn at its new size when the layout or the device's pixel ratio changes.
  const canvases = [attitude, logmap, magnifierCanvas, history, path];
  if (typeof ResizeObserver !== "undefined") {
    const observer = new ResizeObserver(entries => {
      for (const e of entries) {
        const canvas = e.target, width = e.contentRect.width;
        if (width > 0 && width !== canvas.shownWidth) {
          canvas.shownWidth = width;
          if (canvas.redraw) canvas.redraw();
        }
      }
    });
    for (const c of canvases) observer.observe(c);
  }
  const watchRatio = () => {
    const query = window.matchMedia && window.matchMedia(`(resolution: ${window.devicePixelRatio || 1}dppx)`);
    if (!query || !query.addEventListener) return;
    query.addEventListener("change", () => { for (const c of canvases) if (c.redraw) c.redraw(); watchRatio(); },
                           { once: true });
  };
  watchRatio();

  function showControls(except) {
    for (const [p, v] of [[lp0Pair, state.lp0], [tensionPair, state.tension]]) {
      if (except !== p.box) p.box.value = show(v);
      if (except !== p.slider) p.slider.value = String(Math.log10(v));
    }
    stepSelect.value = String(state.stepDeg);
  }
  // a box whose value is not computed (out of range, while typing) is marked, and the notice says why
  function flag(p, text) {
    p.box.setAttribute("aria-invalid", text ? "true" : "false");
    p.box.style.outline = text ? "2px solid #d62728" : "";
    p.box.style.outlineOffset = text ? "1px" : "";
    if (text) notice.textContent = text;
  }

  // The mission panel follows a pair set elsewhere: h, L_f and m̄ are kept, T₀ and L̇₀ solved from Eq. (7).
  function followMission() {
    const h = parseFloat(dimBoxes.altitude_km.box.value) * 1e3, length = parseFloat(dimBoxes.length_km.box.value) * 1e3;
    const mass = parseFloat(dimBoxes.mass_kg.box.value);
    if (!(h >= 0 && length > 0 && mass > 0)) {
      dimMessage.innerHTML = `stale: (${LP}, ${TT}) was set elsewhere, and h, ${LF}, m\u0304 are not a mission`;
      return;
    }
    const [tensionN, speed] = toDimensional(physics, state.lp0, state.tension, h, length, mass);
    dimBoxes.speed_mps.box.value = show6(speed);
    dimBoxes.tension_mN.box.value = show6(tensionN * 1e3);
    root.tetherlibLastMission = { tensionN, speedMps: speed };
    dimMessage.innerHTML = `follows (${LP}, ${TT}) = (${show(state.lp0)}, ${show(state.tension)}): ` +
      `h, ${LF}, m\u0304 kept, T\u2080 and L\u0307\u2080 from Eq. (7)`;
  }

  function drawShownMap(m) {
    drawAttitudeMap(attitude, m.n, k => shadeOfLength(m.finalLength[k], m.outcome[k] === kernel.FULL,
                                                      m.outcome[k] === kernel.FAILED), selected);
  }

  function showMap(m, milliseconds) {
    map = m;
    selected = null;
    ad.textContent = `AD = ${fmt(m.ad, 2)} %`;
    pfd.textContent = `PFD = ${fmt(m.pfd, 2)} %`;
    const found = referencesNear(model.get("references"), m.lp0, m.tension, referenceTolerance);
    paper.textContent = referenceText(found, m.lp0, m.tension);
    extremes.textContent = extremesText(m.extremes);
    const options = (m.drag ? `, k\u0303 = ${m.drag}` : "") + (m.gravity === "exact" ? ", exact gravity" : "");
    point.textContent = (m.by === "kernel"
      ? `computed by the kernel (tetherlib.deployment_map) for (${LP}, ${TT}) = (${show(m.lp0)}, ${show(m.tension)})${options}: ` +
        `${m.n} \u00d7 ${m.n} IPs`
      : `computed in this page for (${LP}, ${TT}) = (${show(m.lp0)}, ${show(m.tension)})${options}: ` +
        `${m.n} \u00d7 ${m.n} IPs (${m.trajectories} integrated, the rest by symmetry) in ${milliseconds.toFixed(0)} ms` +
        (m.workers ? ` on ${m.workers} worker${m.workers > 1 ? "s" : ""}` : "")) +
      (m.failed ? `; ${m.failed} runs failed` : "");
    drawShownMap(m);
    drawLogMap(logmap, logShades, model.get("log_lp0_count"), model.get("log_tension_count"), range, [m.lp0, m.tension]);
    if (lens) openMagnifier(lens.ci, lens.cj);   // the window stays where it was, on the new map
    root.tetherlibLastMap = { lp0: m.lp0, tension: m.tension, stepDeg: m.stepDeg, n: m.n, by: m.by,
                              finalLength: Array.from(m.finalLength), outcome: Array.from(m.outcome),
                              ad: m.ad, pfd: m.pfd, extremes: m.extremes, milliseconds, drag: m.drag,
                              rtol: m.rtol, atol: m.atol, initialLength: m.initialLength, workers: m.workers || 0,
                              references: found.map(r => r.label), drawnAt: performance.now() };
    runInfo.textContent = "";
    runFigures.style.display = "none";
    root.dispatchEvent(new CustomEvent("tetherlib-map", { detail: root.tetherlibLastMap }));
  }

  // engine "page": integrate here (over the page's workers where there are any, else in this thread); the
  // kernel (if any) computes its own read-back.  One map at a time: what is asked for meanwhile is computed next.
  let computing = false, again = false;
  function computeMap() {
    timer = null;
    if (!byPage()) return;
    if (computing) { again = true; return; }
    const s = settings(), started = performance.now(), pool = sharedPool(model.get("method"));
    const show = m => {
      Object.assign(m, { by: "page", drag: s.drag, gravity: "linear", rtol: s.rtol, atol: s.atol,
                         initialLength: s.initialLength, workers: pool ? pool.workers : 0 });
      const milliseconds = performance.now() - started;
      showMap(m, milliseconds);
      model.set("page_map", { lp0: m.lp0, tension: m.tension, step_deg: m.stepDeg, drag: s.drag, by: "page",
                              ad: m.failed ? null : m.ad, pfd: m.failed ? null : m.pfd, milliseconds });
      model.save_changes();   // in the static page there is no kernel: this only updates the local model
    };
    if (!pool) { show(deploymentMap(kernel, state.lp0, state.tension, state.stepDeg, s)); return; }
    computing = true;
    pool.map(state.lp0, state.tension, state.stepDeg, s).then(m => {
      computing = false;
      show(m);
      if (again) { again = false; if (timer === null) timer = setTimeout(computeMap, 0); }
    });
  }

  function showKernelMap() {   // engine "kernel": Python computed the map in the traits
    const c = model.get("computed_for");
    if (byPage() || !c || c.engine !== "kernel") return;
    const n = model.get("n_angles"), s = settings();
    const finalLength = fromBase64(model.get("final_length_b64"), Float64Array);
    const outcome = fromBase64(model.get("outcome_b64"), Int8Array);
    if (finalLength.length !== n * n || outcome.length !== n * n) return;
    let failed = 0;
    for (let k = 0; k < n * n; k++) if (outcome[k] === kernel.FAILED) failed += 1;
    const ad = model.get("current_ad"), pfd = model.get("current_pfd");
    showMap({ lp0: c.lp0, tension: c.tension, stepDeg: c.step_deg, n, angles: attitudeAngles(c.step_deg), finalLength,
              outcome, failed, ad: ad === null ? NaN : ad, pfd: pfd === null ? NaN : pfd,
              extremes: model.get("current_extremes"), by: "kernel", drag: c.drag, gravity: c.gravity,
              rtol: s.rtol, atol: s.atol, initialLength: s.initialLength }, 0);
  }

  // Every change records the latest state; the page computes one map for it when the browser is free
  // again (a drag never queues maps for positions already left), or the kernel computes it.
  function request(changes, except, source) {
    Object.assign(state, changes);
    showControls(except);
    if (source !== "mission") followMission();
    model.set("lp0", state.lp0); model.set("tension", state.tension); model.set("step_deg", state.stepDeg);
    model.save_changes();
    const shown = map && map.lp0 === state.lp0 && map.tension === state.tension && map.stepDeg === state.stepDeg;
    if (byPage() && timer === null && !shown) timer = setTimeout(computeMap, 0);
    if (!byPage() && !shown) point.textContent = `the kernel computes (${show(state.lp0)}, ${show(state.tension)}) \u2026`;
  }
  // A value outside the explorer's ranges is computed at the nearest end, and the page says so.
  function inRange(p, v, what) {
    if (v >= p.lo && v <= p.hi) return v;
    const end = v < p.lo ? p.lo : p.hi;
    notice.textContent = `${what} ${p.label} = ${show6(v)} lies outside [${p.lo}, ${p.hi}]: clamped to ${p.label} = ${end}.`;
    return end;
  }
  for (const p of [lp0Pair, tensionPair]) {
    p.slider.addEventListener("input", () => {
      notice.textContent = "";
      flag(p, "");
      request({ [p.name]: inRange(p, sliderValue(parseFloat(p.slider.value)), "") }, p.slider, "controls");
    });
    // While typing: a value in range is computed at once (the box is left alone); one outside is flagged
    // at once, and computed at the nearest end only when the value is entered (Enter, or leaving the box).
    p.box.addEventListener("input", () => {
      const v = parseFloat(p.box.value);
      if (Number.isFinite(v) && v >= p.lo && v <= p.hi) {
        notice.textContent = "";
        flag(p, "");
        request({ [p.name]: v }, p.box, "controls");
      } else if (Number.isFinite(v)) {
        const end = v < p.lo ? p.lo : p.hi;
        flag(p, `${p.label} = ${show6(v)} lies outside [${p.lo}, ${p.hi}]: not computed; the map still shows ` +
                `${p.label} = ${show(state[p.name])} (Enter computes the nearest end, ${p.label} = ${end}).`);
      } else if (p.box.value.trim() !== "" || p.box.validity.badInput) {
        flag(p, `${p.label} must be a number in [${p.lo}, ${p.hi}]; the map still shows ${p.label} = ${show(state[p.name])}.`);
      }
    });
    p.box.addEventListener("change", () => {
      const v = parseFloat(p.box.value);
      flag(p, "");
      if (v === state[p.name]) return;   // e.g. the blur after a clamped value was shown: nothing new, keep the notice
      if (!Number.isFinite(v)) { notice.textContent = `${p.label} must be a number in [${p.lo}, ${p.hi}]; kept ${show(state[p.name])}.`; }
      else if (v >= p.lo && v <= p.hi) notice.textContent = "";
      request(Number.isFinite(v) ? { [p.name]: inRange(p, v, "typed") } : {}, null, "controls");
    });
  }
  stepSelect.addEventListener("change", () => request({ stepDeg: parseFloat(stepSelect.value) }, null, "controls"));

  function fromDimensional() {
    const values = {};
    for (const [name, { box, factor }] of Object.entries(dimBoxes)) values[name] = parseFloat(box.value) * factor;
    const ok = Object.entries(values).every(([name, v]) => Number.isFinite(v) && (v > 0 || (v === 0 && (name === "altitude_km" || name === "tension_mN"))));
    if (!ok) { dimMessage.textContent = "every value must be a number > 0 (h and T\u2080 may be 0); the pair is unchanged"; return; }
    const [lp0, tension] = toNondimensional(physics, values.altitude_km, values.length_km, values.tension_mN,
                                            values.mass_kg, values.speed_mps);
    root.tetherlibLastDimensional = { lp0, tension };
    notice.textContent = "";
    const pair = { lp0: inRange(lp0Pair, lp0, "from the mission,"), tension: inRange(tensionPair, tension, "from the mission,") };
    dimMessage.textContent = `Eq. (7): (${LP}, ${TT}) = (${show(lp0)}, ${show(tension)})` +
      (pair.lp0 === lp0 && pair.tension === tension ? "" : " \u2014 outside the explorer's ranges; clamped (see above)");
    request(pair, null, "mission");
  }
  for (const { box } of Object.values(dimBoxes)) box.addEventListener("input", fromDimensional);

  // With a kernel (JupyterLab), a pair set from Python moves the page; the page's own model.set
  // calls come back with the values it already has and are ignored (no loop, no rounding).
  for (const [trait, key] of [["lp0", "lp0"], ["tension", "tension"], ["step_deg", "stepDeg"]]) {
    model.on("change:" + trait, () => {
      const value = model.get(trait);
      if (value === state[key] || !Number.isFinite(value)) return;
      if (key === "stepDeg") addStep(value);
      notice.textContent = "";
      for (const p of [lp0Pair, tensionPair]) flag(p, "");
      request({ [key]: value }, null, "python");
    });
  }
  const recompute = () => { map = null; if (byPage()) { if (timer === null) timer = setTimeout(computeMap, 0); } };
  for (const trait of ["engine", "drag", "rtol", "atol", "initial_length", "max_steps"]) model.on("change:" + trait, recompute);
  model.on("change:step_choices", () => { for (const value of model.get("step_choices")) addStep(value); });
  model.on("change:computed_for", showKernelMap);
  model.on("change:references", () => {
    if (map) paper.textContent = referenceText(referencesNear(model.get("references"), map.lp0, map.tension,
                                                             referenceTolerance), map.lp0, map.tension);
  });

  // One IP's trajectory: its run, its cell marked on the map (and in the magnifier).
  function showTrajectory(i, j) {
    const m = map;
    const run = trajectory(kernel, m.lp0, m.tension, m.angles[i], m.angles[j], settings());
    selected = [i, j];
    drawShownMap(m);
    if (lens) drawMagnifier(magnifierCanvas, m, lens, k => shadeOfLength(m.finalLength[k], m.outcome[k] === kernel.FULL,
                                                                       m.outcome[k] === kernel.FAILED), selected);
    const ending = run.outcome === kernel.FULL ? "full deployment (L\u0303 = 1)"
      : run.outcome === kernel.STOPPED ? `stopped (L\u0303\u2032 = 0) at L\u0303 = ${fmt(run.finalLength, 4)}` : "failed";
    runInfo.textContent = `IP (\u03b8\u2080, \u03c6\u2080) = (${run.pitch0Deg}\u00b0, ${run.roll0Deg}\u00b0): ${ending} at ` +
      `t\u0303 = ${fmt(run.finalTime, 3)} after ${run.steps} steps (dot: the terminal event).`;
    runFigures.style.display = "flex";
    drawTrajectory(history, run);
    drawPath(path, run);
    root.tetherlibLastTrajectory = { pitchDeg: run.pitch0Deg, rollDeg: run.roll0Deg, finalLength: run.finalLength,
                                     outcome: run.outcome, steps: run.steps, finalTime: run.finalTime,
                                     samples: run.time.length };
  }

  // The magnifier (a tap on a touch screen, or cells under 4 px): the IPs around (ci, cj), ≥ 28 px a cell.
  const MIN_CELL = 28;
  function openMagnifier(ci, cj) {
    const m = map, n = m.n, room = attitudeBox.getBoundingClientRect().width || attitude.logical.width;
    let k = Math.floor((room - MAG.left - MAG.right) / MIN_CELL);
    k = Math.max(1, Math.min(n, k - (k % 2 === 0 ? 1 : 0)));
    const cell = Math.floor((room - MAG.left - MAG.right) / k);
    const clamp = (c) => Math.max(0, Math.min(n - k, c - (k - 1) / 2));
    lens = { ci, cj, i0: clamp(ci), j0: clamp(cj), k, cell };
    const size = magnifierSize(k, cell);
    magnifierCanvas.logical = size;
    magnifierCanvas.shownWidth = size.width;
    magnifierCanvas.style.width = `${size.width}px`;
    magnifierCanvas.style.height = `${size.height}px`;
    magnifierCanvas.style.aspectRatio = `${size.width} / ${size.height}`;
    magnifier.hidden = false;
    const a = m.angles;
    magnifierInfo.innerHTML = `\u03b8\u2080 ${a[lens.i0]}\u00b0 to ${a[lens.i0 + k - 1]}\u00b0, ` +
      `\u03c6\u2080 ${a[lens.j0]}\u00b0 to ${a[lens.j0 + k - 1]}\u00b0 (final length, % of ${LF}): tap an IP for its trajectory`;
    drawMagnifier(magnifierCanvas, m, lens, k2 => shadeOfLength(m.finalLength[k2], m.outcome[k2] === kernel.FULL,
                                                               m.outcome[k2] === kernel.FAILED), selected);
    root.tetherlibMagnifier = { i0: lens.i0, j0: lens.j0, k, cell, left: MAG.left, top: MAG.top };
  }
  function closeMagnifier() {
    lens = null;
    magnifier.hidden = true;
    root.tetherlibMagnifier = null;
  }
  magnifierClose.addEventListener("click", closeMagnifier);

  const rememberPointer = event => { pointerType = event.pointerType || "mouse"; };
  attitude.addEventListener("pointerdown", rememberPointer);
  magnifierCanvas.addEventListener("pointerdown", rememberPointer);
  attitude.addEventListener("click", event => {
    if (!map || map.gravity === "exact") return;   // the page integrates linear gravity only
    const f = axesFrame(attitude.logical.width, attitude.logical.height), [x, y] = pointerAt(attitude, event);
    const u = (x - f.x) / f.w, v = (y - f.y) / f.h;
    if (u < 0 || u >= 1 || v < 0 || v >= 1) return;
    const n = map.n, j = Math.floor(u * n), i = n - 1 - Math.floor(v * n);
    const cellPx = attitude.getBoundingClientRect().width * (f.w / attitude.logical.width) / n;
    if (pointerType === "touch" || pointerType === "pen" || cellPx < 4) openMagnifier(i, j);
    else showTrajectory(i, j);
  });
  magnifierCanvas.addEventListener("click", event => {
    if (!lens || !map || map.gravity === "exact") return;
    const [x, y] = pointerAt(magnifierCanvas, event);
    const c = Math.floor((x - MAG.left) / lens.cell), r = Math.floor((y - MAG.top) / lens.cell);
    if (c < 0 || c >= lens.k || r < 0 || r >= lens.k) return;
    showTrajectory(lens.i0 + lens.k - 1 - r, lens.j0 + c);
  });
  showControls(null);
  followMission();
  if (byPage()) computeMap();
  else showKernelMap();
}

export default { render };
