//! Allocation-free scalar root finding for the profile families.
//!
//! The distance of a profile family, as a function of its velocity parameter, is smooth
//! between known breakpoints but has square-root cusps at them (a phase length grows like
//! √(v − s)). Sampling in θ with x = lo + (hi − lo)(1 − cos πθ)/2 turns those ends into
//! smooth, sample-able behaviour; sign changes are refined with the Illinois method, and
//! sampled local extrema of |f| are searched for touching (double) roots, which is exactly
//! where targets on the edge of the feasible set put them.

/// A parameter value as (breakpoint, offset): the offset from a cusp stays exact even when
/// far below one ulp of the value itself.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Param {
    /// The breakpoint it is measured from.
    pub base: f64,
    /// The offset.
    pub off: f64,
}

impl Param {
    /// A plain value.
    #[inline]
    pub fn at(x: f64) -> Param {
        Param { base: x, off: 0.0 }
    }

    /// The value (rounded).
    #[inline]
    pub fn x(&self) -> f64 {
        self.base + self.off
    }
}

/// Capacity of a root list.
pub const MAX_ROOTS: usize = 16;

/// A fixed-capacity list of roots.
#[derive(Clone, Copy, Debug)]
pub struct Roots {
    /// The roots, unsorted.
    pub x: [Param; MAX_ROOTS],
    /// How many are valid.
    pub n: usize,
}

impl Default for Roots {
    fn default() -> Self {
        Roots {
            x: [Param::at(0.0); MAX_ROOTS],
            n: 0,
        }
    }
}

impl Roots {
    /// Adds a root (dropped silently when full; the capacity is far above what the families
    /// produce).
    #[inline]
    pub fn push(&mut self, x: Param) {
        if self.n < MAX_ROOTS {
            self.x[self.n] = x;
            self.n += 1;
        }
    }

    /// The roots as a slice.
    pub fn as_slice(&self) -> &[Param] {
        &self.x[..self.n]
    }

    /// Sorts ascending (insertion sort: n is tiny).
    pub fn sort(&mut self) {
        for i in 1..self.n {
            let mut k = i;
            while k > 0 && self.x[k - 1].x() > self.x[k].x() {
                self.x.swap(k - 1, k);
                k -= 1;
            }
        }
    }
}

/// The cosine map of θ in [0, 1] onto [lo, hi], as an offset from the nearer end.
#[inline]
pub fn map(lo: f64, hi: f64, th: f64) -> Param {
    let w = hi - lo;
    if th <= 0.0 {
        Param::at(lo)
    } else if th >= 1.0 {
        Param::at(hi)
    } else if th < 0.5 {
        Param {
            base: lo,
            off: w * 0.5 * (1.0 - (std::f64::consts::PI * th).cos()),
        }
    } else {
        Param {
            base: hi,
            off: -w * 0.5 * (1.0 + (std::f64::consts::PI * th).cos()),
        }
    }
}

/// [`map`] at the sample θ = i / [`SAMPLES`], from a table (no cosine).
#[inline]
fn sample(lo: f64, hi: f64, i: usize) -> Param {
    // 0.5 (1 − cos(π i / 6)) for i = 1, 2, and its mirror from hi for i = 3, 4, 5.
    const NEAR: [f64; 4] = [0.0, 0.066_987_298_107_780_65, 0.25, 0.5];
    let w = hi - lo;
    match i {
        0 => Param::at(lo),
        1 | 2 => Param {
            base: lo,
            off: w * NEAR[i],
        },
        3..SAMPLES => Param {
            base: hi,
            off: -w * NEAR[SAMPLES - i],
        },
        _ => Param::at(hi),
    }
}

/// Illinois (modified regula falsi) on θ for g(θ) with g(a), g(b) of opposite signs (or one
/// zero). Returns θ of the root. Stops when |g| <= tol or the bracket collapses.
pub fn illinois(
    g: &mut impl FnMut(f64) -> f64,
    mut a: f64,
    mut fa: f64,
    mut b: f64,
    mut fb: f64,
    tol: f64,
) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let mut side = 0i32;
    for it in 0..200 {
        // Every 8th step bisect, so pathological (cusp-shaped) functions still converge.
        let mut c = if it % 8 == 7 {
            0.5 * (a + b)
        } else {
            (a * fb - b * fa) / (fb - fa)
        };
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        if c == a || c == b {
            break;
        }
        let fc = g(c);
        if fc.is_nan() {
            break;
        }
        if fc.abs() <= tol {
            return c;
        }
        if (fc > 0.0) == (fb > 0.0) {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    if fa.abs() < fb.abs() { a } else { b }
}

/// Number of sampling intervals per piece.
const SAMPLES: usize = 6;

/// Finds the roots of f on [lo, hi] (f(x) = value), including touching roots where the
/// minimum of |f| is within `touch_tol`. Appends x values to `out`.
///
/// `f_lo`: f(lo) when the caller has it (the previous piece's end), saving one evaluation.
/// Returns f(hi), for the next piece.
pub fn find_roots(
    f: &mut impl FnMut(Param) -> f64,
    lo: f64,
    hi: f64,
    tol: f64,
    touch_tol: f64,
    out: &mut Roots,
    f_lo: Option<f64>,
) -> f64 {
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        let fl = f_lo.unwrap_or_else(|| f(Param::at(lo)));
        if hi == lo && fl.abs() <= touch_tol {
            out.push(Param::at(lo));
        }
        return if hi == lo { fl } else { f(Param::at(hi)) };
    }
    let mut th = [0.0; SAMPLES + 1];
    let mut gv = [0.0; SAMPLES + 1];
    for i in 0..=SAMPLES {
        th[i] = i as f64 / SAMPLES as f64;
        gv[i] = match (i, f_lo) {
            (0, Some(v)) => v,
            _ => f(sample(lo, hi, i)),
        };
    }
    let mut g = |th: f64| f(map(lo, hi, th));
    for i in 0..=SAMPLES {
        // A piece end is a profile boundary (a phase of zero length: the tail of a profile
        // whose first arc has just been passed, the 1 kHz re-plan case). Its residual is the
        // rounding of the absolute position, so it counts within the touch tolerance.
        let lim = if i == 0 || i == SAMPLES {
            touch_tol
        } else {
            tol
        };
        if gv[i].abs() <= lim {
            out.push(map(lo, hi, th[i]));
        }
    }
    for i in 0..SAMPLES {
        let (a, b, fa, fb) = (th[i], th[i + 1], gv[i], gv[i + 1]);
        if fa.is_nan() || fb.is_nan() || fa.abs() <= tol || fb.abs() <= tol {
            continue;
        }
        if (fa > 0.0) != (fb > 0.0) {
            let r = illinois(&mut g, a, fa, b, fb, tol);
            out.push(map(lo, hi, r));
        }
    }
    // Touching roots: local minima of |g| among the samples (interior and at the ends).
    for i in 0..=SAMPLES {
        let fi = gv[i];
        if fi.is_nan() || fi.abs() <= tol {
            continue;
        }
        let left = if i > 0 {
            gv[i - 1]
        } else {
            f64::INFINITY * fi.signum()
        };
        let right = if i < SAMPLES {
            gv[i + 1]
        } else {
            f64::INFINITY * fi.signum()
        };
        if left.is_nan() || right.is_nan() {
            continue;
        }
        let same = (left > 0.0) == (fi > 0.0) && (right > 0.0) == (fi > 0.0);
        if !same || fi.abs() > left.abs() || fi.abs() > right.abs() {
            continue;
        }
        if i == 0 || i == SAMPLES {
            // A minimum at a piece end: only an end root (within the touch tolerance, pushed
            // above) counts.
            continue;
        }
        let a = if i > 0 { th[i - 1] } else { 0.0 };
        let b = if i < SAMPLES { th[i + 1] } else { 1.0 };
        touch_search(&mut g, a, b, fi, tol, touch_tol, lo, hi, out);
    }
    gv[SAMPLES]
}

/// [`find_roots`] on every piece between consecutive breakpoints `br` (sorted ascending;
/// empty pieces are skipped). Adjacent pieces share an end, so its value is evaluated once.
pub fn find_roots_piecewise(
    f: &mut impl FnMut(Param) -> f64,
    br: &[f64],
    tol: f64,
    touch_tol: f64,
    out: &mut Roots,
) {
    let mut f_end = None;
    for w in br.windows(2) {
        if w[1] > w[0] {
            f_end = Some(find_roots(f, w[0], w[1], tol, touch_tol, out, f_end));
        }
    }
}

/// Golden-section search for the minimum of |g| on [a, b] (g of one sign at the samples);
/// records a double root if the minimum touches zero, or both roots if it crosses.
#[allow(clippy::too_many_arguments)]
fn touch_search(
    g: &mut impl FnMut(f64) -> f64,
    a: f64,
    b: f64,
    sign_ref: f64,
    tol: f64,
    touch_tol: f64,
    lo: f64,
    hi: f64,
    out: &mut Roots,
) {
    const R: f64 = 0.618_033_988_749_894_9;
    let (mut ga, mut gb) = (g(a), g(b));
    let (mut a, mut b) = (a, b);
    let mut c = b - R * (b - a);
    let mut d = a + R * (b - a);
    let mut gc = g(c);
    let mut gd = g(d);
    for _ in 0..40 {
        for (x, gx) in [(c, gc), (d, gd)] {
            if (gx > 0.0) != (sign_ref > 0.0) && gx != 0.0 {
                // Crossed: two simple roots around x.
                let r1 = illinois(g, a, ga, x, gx, tol);
                let r2 = illinois(g, x, gx, b, gb, tol);
                out.push(map(lo, hi, r1));
                out.push(map(lo, hi, r2));
                return;
            }
        }
        if gc.abs() < gd.abs() {
            b = d;
            gb = gd;
            d = c;
            gd = gc;
            c = b - R * (b - a);
            gc = g(c);
        } else {
            a = c;
            ga = gc;
            c = d;
            gc = gd;
            d = a + R * (b - a);
            gd = g(d);
        }
        if (b - a).abs() < 1e-14 {
            break;
        }
    }
    let (x, gx) = if gc.abs() < gd.abs() {
        (c, gc)
    } else {
        (d, gd)
    };
    if gx.abs() <= touch_tol {
        out.push(map(lo, hi, x));
    }
}
