//! Allocation-free scalar root finding for the profile families.
//!
//! The distance of a profile family, as a function of its velocity parameter, is smooth
//! between known breakpoints but has square-root cusps at them (a phase length grows like
//! √(v − s)). Sampling in θ with x = lo + (hi − lo)·θ²(3 − 2θ) turns those ends into
//! smooth, sample-able behaviour; sign changes are refined with Brent's method, and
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

    /// Whether `self` lies below `other`, exactly: values that round to the same double (a
    /// root a fraction of an ulp from its breakpoint) are ordered by their offsets. (Equal
    /// rounded values have bases so close that their difference is exact.)
    #[inline]
    pub fn below(&self, other: &Param) -> bool {
        let (x, y) = (self.x(), other.x());
        if x != y {
            return x < y;
        }
        (self.base - other.base) + (self.off - other.off) < 0.0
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

    /// Sorts ascending, exactly ([`Param::below`]; insertion sort: n is tiny).
    ///
    /// By rounded value alone, a range end and a root 2.3e-16 from it (a joint cruising at
    /// vmax 8.7e-9 from its target) could come out in either order, and the sign of f
    /// beside them was then taken from the wrong one: a feasible component where there was
    /// none, and a trajectory 37 rad off its target (random case 940985).
    pub fn sort(&mut self) {
        for i in 1..self.n {
            let mut k = i;
            while k > 0 && self.x[k].below(&self.x[k - 1]) {
                self.x.swap(k - 1, k);
                k -= 1;
            }
        }
    }
}

/// The smoothstep map x = lo + (hi − lo)·θ²(3 − 2θ) of θ in [0, 1] onto [lo, hi], as an
/// offset from the nearer end. Its slope vanishes at both ends, so a square-root cusp there
/// becomes linear in θ; a polynomial costs far less than the cosine map it replaced (11 %
/// of a calculation).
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
            off: w * smoothstep(th),
        }
    } else {
        Param {
            base: hi,
            off: -w * smoothstep(1.0 - th),
        }
    }
}

/// The linear map x = lo + (hi − lo)·θ, as an offset from the nearer end (for residuals
/// that are smooth up to the ends, where [`map`]'s flattening would only add curvature).
/// `lo > hi` is allowed: θ then runs from `lo` down to `hi`.
#[inline]
pub fn lerp(lo: f64, hi: f64, th: f64) -> Param {
    let w = hi - lo;
    if th <= 0.0 {
        Param::at(lo)
    } else if th >= 1.0 {
        Param::at(hi)
    } else if th < 0.5 {
        Param {
            base: lo,
            off: w * th,
        }
    } else {
        Param {
            base: hi,
            off: -w * (1.0 - th),
        }
    }
}

/// θ²(3 − 2θ).
#[inline]
fn smoothstep(th: f64) -> f64 {
    th * th * (3.0 - 2.0 * th)
}

/// [`map`] at the sample θ = i / n: for n = [`SAMPLES`], from a table.
#[inline]
fn sample(lo: f64, hi: f64, i: usize, n: usize) -> Param {
    if n != SAMPLES {
        return map(lo, hi, i as f64 / n as f64);
    }
    // smoothstep(i / 6) for i = 1, 2, 3 (8/108, 7/27, 1/2), and its mirror from hi for
    // i = 3, 4, 5: the exact values, which `map` at θ = i / 6 computes to within an ulp.
    const NEAR: [f64; 4] = [0.0, 8.0 / 108.0, 7.0 / 27.0, 0.5];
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

/// Brent's method (inverse quadratic interpolation and secant steps, bisection whenever they
/// do not shrink the bracket fast enough) for g on [a, b], g(a) and g(b) of opposite signs
/// (or one zero). Returns the root: where |g| <= tol, or the bracket's best end once the
/// bracket is a few ulps wide.
///
/// Regula falsi variants (Illinois, Anderson–Björck) were measured first: 11 evaluations per
/// root on the fixtures, with a tail of 30–60 on residuals that are flat over most of the
/// bracket and steep near the root. Brent's bisection fallback bounds that tail.
pub fn bracketed_root(
    g: &mut impl FnMut(f64) -> f64,
    a: f64,
    fa: f64,
    b: f64,
    fb: f64,
    tol: f64,
) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    // b: the best point so far; c: the end of the bracket of the other sign; a: the previous b.
    let (mut a, mut fa, mut b, mut fb) = (a, fa, b, fb);
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            (c, fc) = (a, fa);
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            (a, fa) = (b, fb);
            (b, fb) = (c, fc);
            (c, fc) = (a, fa);
        }
        let xtol = 2.0 * f64::EPSILON * b.abs();
        let xm = 0.5 * (c - b);
        if xm.abs() <= xtol || fb.abs() <= tol {
            break;
        }
        let mut step_is_bisection = true;
        if e.abs() >= xtol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q) = if a == c {
                (2.0 * xm * s, 1.0 - s)
            } else {
                let q = fa / fc;
                let r = fb / fc;
                (
                    s * (2.0 * xm * q * (q - r) - (b - a) * (r - 1.0)),
                    (q - 1.0) * (r - 1.0) * (s - 1.0),
                )
            };
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * xm * q - (xtol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
                step_is_bisection = false;
            }
        }
        if step_is_bisection {
            d = xm;
            e = d;
        }
        (a, fa) = (b, fb);
        b += if d.abs() > xtol {
            d
        } else if xm > 0.0 {
            xtol
        } else {
            -xtol
        };
        fb = g(b);
        if fb.is_nan() {
            // Outside the family's domain: the previous point is the best known.
            return a;
        }
    }
    b
}

/// Newton's method safeguarded by a bracket, for g on [a, b] with g(a) and g(b) of opposite
/// signs (or one zero), where `g` returns the value and the slope. Starts at the secant
/// point of the ends; a Newton step that leaves the bracket, or does not halve the step
/// before last, is replaced by bisection. Returns where |g| <= tol, or the best point once
/// the step is a few ulps.
///
/// On step 2's residual it takes half of Brent's evaluations (measured on the 4-joint
/// fixtures: 14 instead of 28.5 per case), at the cost of one slope per evaluation.
pub fn newton_root(
    g: &mut impl FnMut(f64) -> (f64, f64),
    a: f64,
    fa: f64,
    b: f64,
    fb: f64,
    tol: f64,
) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    // neg / pos: the bracket ends where g < 0 and g > 0.
    let (mut neg, mut pos) = if fa < 0.0 { (a, b) } else { (b, a) };
    let mut x = a - fa * (b - a) / (fb - fa);
    if !(x > a.min(b) && x < a.max(b)) {
        x = 0.5 * (a + b);
    }
    let mut step_old = (b - a).abs();
    let mut step = step_old;
    let (mut best, mut best_f) = if fa.abs() < fb.abs() {
        (a, fa)
    } else {
        (b, fb)
    };
    for _ in 0..100 {
        let (fx, dfx) = g(x);
        if fx.is_nan() {
            return best;
        }
        if fx.abs() < best_f.abs() {
            (best, best_f) = (x, fx);
        }
        if fx.abs() <= tol {
            return x;
        }
        if fx < 0.0 {
            neg = x;
        } else {
            pos = x;
        }
        let (lo, hi) = (neg.min(pos), neg.max(pos));
        let dx = fx / dfx;
        // A Newton step below the resolution of x: the root is as exact as x can be. (An
        // infinite slope, at a cusp, proves nothing: bisection.)
        if dfx.is_finite() && dx.abs() <= 2.0 * f64::EPSILON * x.abs() {
            return best;
        }
        let newton = x - dx;
        let next = if newton.is_finite()
            && newton > lo
            && newton < hi
            && (2.0 * (newton - x)).abs() <= step_old
        {
            newton
        } else {
            0.5 * (lo + hi)
        };
        step_old = step;
        step = (next - x).abs();
        if step <= 2.0 * f64::EPSILON * x.abs().max(next.abs())
            || hi - lo <= 4.0 * f64::EPSILON * hi.abs().max(lo.abs())
        {
            return best;
        }
        x = next;
    }
    best
}

/// The root of f between `a` and `b` (values of opposite signs) by [`newton_root`] in
/// u ∈ [0, 1] measured from the end where |f| is smaller, x = x0 + u·(x1 − x0) kept as an
/// offset from the nearer end ([`lerp`]). Floating point is densest near u = 0, so a root
/// a tiny distance from that end keeps its relative precision: next to a cusp, the common
/// case of tiny moves (measured: measured from the far end instead, a 3e-9 move lost
/// 1.2e-10 of its duration). `fs` returns f and df/dx.
pub fn newton_between(
    fs: &mut impl FnMut(Param) -> (f64, f64),
    (a, fa): (f64, f64),
    (b, fb): (f64, f64),
    tol: f64,
) -> Param {
    let ((x0, f0), (x1, f1)) = if fb.abs() < fa.abs() {
        ((b, fb), (a, fa))
    } else {
        ((a, fa), (b, fb))
    };
    let w = x1 - x0;
    let mut g = |u: f64| {
        let (v, s) = fs(lerp(x0, x1, u));
        (v, s * w)
    };
    lerp(x0, x1, newton_root(&mut g, 0.0, f0, 1.0, f1, tol))
}

/// Number of sampling intervals per piece, by default.
pub const SAMPLES: usize = 6;
/// The most sampling intervals per piece.
pub const MAX_SAMPLES: usize = 32;

/// Finds the roots of f on [lo, hi] (f(x) = value), including touching roots where the
/// minimum of |f| is within `touch_tol`. Appends x values to `out`.
///
/// `samples`: sampling intervals (2..=[`MAX_SAMPLES`]). `f_lo`: f(lo) when the caller has
/// it (the previous piece's end), saving one evaluation. Returns f(hi), for the next piece.
#[allow(clippy::too_many_arguments)]
pub fn find_roots(
    f: &mut impl FnMut(Param) -> f64,
    lo: f64,
    hi: f64,
    samples: usize,
    tol: f64,
    touch_tol: f64,
    out: &mut Roots,
    f_lo: Option<f64>,
) -> f64 {
    let n = samples.clamp(2, MAX_SAMPLES);
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        let fl = f_lo.unwrap_or_else(|| f(Param::at(lo)));
        if hi == lo && fl.abs() <= touch_tol {
            out.push(Param::at(lo));
        }
        return if hi == lo { fl } else { f(Param::at(hi)) };
    }
    let mut th = [0.0; MAX_SAMPLES + 1];
    let mut gv = [0.0; MAX_SAMPLES + 1];
    for i in 0..=n {
        th[i] = i as f64 / n as f64;
        gv[i] = match (i, f_lo) {
            (0, Some(v)) => v,
            _ => f(sample(lo, hi, i, n)),
        };
    }
    let mut g = |th: f64| f(map(lo, hi, th));
    for i in 0..=n {
        // A piece end is a profile boundary (a phase of zero length: the tail of a profile
        // whose first arc has just been passed, the 1 kHz re-plan case). Its residual is the
        // rounding of the absolute position, so it counts within the touch tolerance.
        let lim = if i == 0 || i == n { touch_tol } else { tol };
        if gv[i].abs() <= lim {
            out.push(map(lo, hi, th[i]));
        }
    }
    for i in 0..n {
        let (a, b, fa, fb) = (th[i], th[i + 1], gv[i], gv[i + 1]);
        if fa.is_nan() || fb.is_nan() || fa.abs() <= tol || fb.abs() <= tol {
            continue;
        }
        if (fa > 0.0) != (fb > 0.0) {
            let r = bracketed_root(&mut g, a, fa, b, fb, tol);
            out.push(map(lo, hi, r));
        }
    }
    // Touching roots: local minima of |g| among the samples (interior and at the ends).
    for i in 0..=n {
        let fi = gv[i];
        if fi.is_nan() || fi.abs() <= tol {
            continue;
        }
        let left = if i > 0 {
            gv[i - 1]
        } else {
            f64::INFINITY * fi.signum()
        };
        let right = if i < n {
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
        if i == 0 || i == n {
            // A minimum at a piece end: only an end root (within the touch tolerance, pushed
            // above) counts.
            continue;
        }
        touch_search(
            &mut g,
            (th[i - 1], gv[i - 1]),
            (th[i], fi),
            (th[i + 1], gv[i + 1]),
            tol,
            touch_tol,
            lo,
            hi,
            out,
        );
    }
    gv[n]
}

/// What the caller knows of f's shape between its breakpoints.
#[derive(Clone, Copy, Debug)]
pub struct Shape {
    /// f is strictly monotone outside this open interval (whose ends are breakpoints): a
    /// piece there has at most one root, found from its end values alone, with no interior
    /// samples and no search for touching roots.
    pub monotone_outside: (f64, f64),
    /// f is a quadratic polynomial on each monotone piece outside this open interval (whose
    /// ends are breakpoints): its root there is solved for, not searched.
    pub quadratic_outside: (f64, f64),
    /// A piece no wider than this is a rounding artifact (two breakpoints that are one value
    /// in exact arithmetic, such as a stop velocity of 1e-17 beside 0): only its ends and at
    /// most one sign change count. Sampled, its interior gives a flood of roots of rounding
    /// noise (measured: 16 on a state on its final arc, which crowded out the arc itself).
    pub min_width: f64,
    /// Sampling intervals of each piece that is sampled (see [`find_roots`]).
    pub samples: usize,
}

impl Shape {
    /// Nothing known: every piece is sampled.
    pub const UNKNOWN: Shape = Shape {
        monotone_outside: (f64::NEG_INFINITY, f64::INFINITY),
        quadratic_outside: (f64::NEG_INFINITY, f64::INFINITY),
        min_width: 0.0,
        samples: SAMPLES,
    };
}

/// f with its slope df/dx, where the caller has it: the root of a monotone run is then
/// refined by Newton's method instead of Brent's.
pub type Slope<'a> = Option<&'a mut dyn FnMut(Param) -> (f64, f64)>;

/// [`find_roots`] on every piece between consecutive breakpoints `br` (sorted ascending;
/// empty pieces are skipped), using what `shape` says of f. Adjacent pieces share an end, so
/// its value is evaluated once.
pub fn find_roots_piecewise(
    f: &mut impl FnMut(Param) -> f64,
    mut slope: Slope<'_>,
    br: &[f64],
    shape: &Shape,
    tol: f64,
    touch_tol: f64,
    out: &mut Roots,
) {
    let (mono_lo, mono_hi) = shape.monotone_outside;
    let plain = |lo: f64, hi: f64| hi - lo <= shape.min_width || hi <= mono_lo || lo >= mono_hi;
    // f at br[i], carried from piece to piece.
    let mut f_end = None;
    let mut i = 0;
    while i + 1 < br.len() {
        let (lo, hi) = (br[i], br[i + 1]);
        if hi <= lo {
            i += 1;
        } else if plain(lo, hi) {
            // The whole run of monotone pieces at once: its ends decide whether it holds a
            // root at all, and only then are its inner breakpoints evaluated.
            let mut k = i + 1;
            while k + 1 < br.len() && (br[k + 1] <= br[k] || plain(br[k], br[k + 1])) {
                k += 1;
            }
            let run = &br[i..=k];
            let fe = monotone_run(f, &mut slope, run, shape, tol, touch_tol, out, f_end);
            f_end = Some(fe);
            i = k;
        } else {
            f_end = Some(find_roots(
                f,
                lo,
                hi,
                shape.samples,
                tol,
                touch_tol,
                out,
                f_end,
            ));
            i += 1;
        }
    }
}

/// [`find_roots`] for a run of pieces (breakpoints `pts`) on which f is strictly monotone:
/// the ends within the touch tolerance, and the one sign change, located among the inner
/// breakpoints by bisection and refined on its piece: solved where f is quadratic, else by
/// Newton's method in x itself with the caller's slope (f is smooth inside a piece, and
/// with exact slopes [`map`]'s flattening only slows it: 15 % more evaluations measured),
/// else by Brent's method in θ. Returns f at the run's end.
#[allow(clippy::too_many_arguments)]
fn monotone_run(
    f: &mut impl FnMut(Param) -> f64,
    slope: &mut Slope<'_>,
    pts: &[f64],
    shape: &Shape,
    tol: f64,
    touch_tol: f64,
    out: &mut Roots,
    f_lo: Option<f64>,
) -> f64 {
    let last = pts.len() - 1;
    let fa = f_lo.unwrap_or_else(|| f(Param::at(pts[0])));
    let fb = f(Param::at(pts[last]));
    if fa.abs() <= touch_tol {
        out.push(Param::at(pts[0]));
    }
    if fb.abs() <= touch_tol {
        out.push(Param::at(pts[last]));
    }
    let crosses = |x: f64, y: f64| x.abs() > tol && y.abs() > tol && (x > 0.0) != (y > 0.0);
    if fa.is_nan() || fb.is_nan() || !crosses(fa, fb) {
        return fb;
    }
    let (mut lo, mut hi, mut flo, mut fhi) = (0, last, fa, fb);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        let fm = f(Param::at(pts[mid]));
        if fm.abs() <= touch_tol {
            out.push(Param::at(pts[mid]));
        }
        if fm.is_nan() || fm.abs() <= tol {
            return fb;
        }
        if crosses(flo, fm) {
            (hi, fhi) = (mid, fm);
        } else {
            (lo, flo) = (mid, fm);
        }
    }
    let (a, b) = (pts[lo], pts[hi]);
    let (q_lo, q_hi) = shape.quadratic_outside;
    if b <= q_lo || a >= q_hi {
        out.push(quadratic_root(f, (a, flo), (b, fhi), tol));
    } else if let Some(fs) = slope.as_mut() {
        out.push(newton_between(fs, (a, flo), (b, fhi), tol));
    } else {
        let mut g = |th: f64| f(map(a, b, th));
        let r = bracketed_root(&mut g, 0.0, flo, 1.0, fhi, tol);
        out.push(map(a, b, r));
    }
    fb
}

/// The root of f on [a, b] (a sign change between the ends) where f is a quadratic
/// polynomial: the parabola through the ends and the midpoint, solved in the stable form,
/// then checked; a residual above `tol` (rounding of the fit) is polished by Brent's
/// method on the side of the bracket that holds the root, a few ulps wide.
fn quadratic_root(
    f: &mut impl FnMut(Param) -> f64,
    (a, fa): (f64, f64),
    (b, fb): (f64, f64),
    tol: f64,
) -> Param {
    let h = 0.5 * (b - a);
    let m = a + h;
    let fm = f(Param::at(m));
    // f = c0 + c1·u + c2·u² in u = (x − m)/h: f(−1) = fa, f(0) = fm, f(1) = fb.
    let (c0, c1, c2) = (fm, 0.5 * (fb - fa), 0.5 * (fa + fb) - fm);
    let disc = c1 * c1 - 4.0 * c2 * c0;
    let q = -0.5 * (c1 + c1.signum() * disc.max(0.0).sqrt());
    let inside = |u: f64| (-1.0..=1.0).contains(&u);
    let u = [q / c2, c0 / q]
        .into_iter()
        .find(|&u| u.is_finite() && inside(u))
        .unwrap_or(0.0);
    // As an offset from the nearer end, which keeps a root next to a cusp exact.
    let at = |u: f64| {
        if u < 0.0 {
            Param {
                base: a,
                off: h * (u + 1.0),
            }
        } else {
            Param {
                base: b,
                off: -h * (1.0 - u),
            }
        }
    };
    let x = at(u);
    let fx = f(x);
    if fx.abs() <= tol || fx.is_nan() {
        return x;
    }
    // Polish on the side of u that holds the sign change.
    let (lo, flo, hi, fhi) = if (fx > 0.0) == (fa > 0.0) {
        (u, fx, 1.0, fb)
    } else {
        (-1.0, fa, u, fx)
    };
    let mut g = |u: f64| f(at(u));
    at(bracketed_root(&mut g, lo, flo, hi, fhi, tol))
}

/// Brent's minimization (golden-section steps, parabolic steps where they behave) of
/// s·g on the sample bracket [a, b] around the sampled local minimum x0 of |g|, s the
/// samples' sign. Records a double root where the minimum touches zero within `touch_tol`,
/// or both simple roots where g crosses. The bracket ends' values are the samples', so
/// nothing is evaluated twice. The search runs to the minimum even once |g| is within the
/// touch tolerance: the root's profile is a duration of its own, which must be the
/// extremum's.
#[allow(clippy::too_many_arguments)]
fn touch_search(
    g: &mut impl FnMut(f64) -> f64,
    (a, ga): (f64, f64),
    (x0, g0): (f64, f64),
    (b, gb): (f64, f64),
    tol: f64,
    touch_tol: f64,
    lo: f64,
    hi: f64,
    out: &mut Roots,
) {
    // The step of a golden section, (3 − √5)/2.
    const GOLD: f64 = 0.381_966_011_250_105_1;
    // Absolute tolerance in θ: the minimum's value is then exact to far below the touch
    // tolerance (f − f_min grows with the square of the distance to the minimum).
    const XTOL: f64 = 1e-9;
    let sgn = if g0 > 0.0 { 1.0 } else { -1.0 };
    let (mut lo_t, mut hi_t) = (a, b);
    let (mut x, mut w, mut v) = (x0, x0, x0);
    let (mut fx, mut fw, mut fv) = (sgn * g0, sgn * g0, sgn * g0);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..100 {
        let m = 0.5 * (lo_t + hi_t);
        if (x - m).abs() <= 2.0 * XTOL - 0.5 * (hi_t - lo_t) {
            break;
        }
        let mut parabolic = false;
        if e.abs() > XTOL {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            if p.abs() < (0.5 * q * e).abs() && p > q * (lo_t - x) && p < q * (hi_t - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - lo_t < 2.0 * XTOL || hi_t - u < 2.0 * XTOL {
                    d = if m >= x { XTOL } else { -XTOL };
                }
                parabolic = true;
            }
        }
        if !parabolic {
            e = if x >= m { lo_t - x } else { hi_t - x };
            d = GOLD * e;
        }
        let u = if d.abs() >= XTOL {
            x + d
        } else if d >= 0.0 {
            x + XTOL
        } else {
            x - XTOL
        };
        let gu = g(u);
        if gu.is_nan() {
            break;
        }
        let fu = sgn * gu;
        if fu < 0.0 {
            // Crossed: two simple roots, bracketed by the samples' ends.
            out.push(map(lo, hi, bracketed_root(g, a, ga, u, gu, tol)));
            out.push(map(lo, hi, bracketed_root(g, u, gu, b, gb, tol)));
            return;
        }
        if fu <= fx {
            if u >= x {
                lo_t = x;
            } else {
                hi_t = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                lo_t = u;
            } else {
                hi_t = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    if fx <= touch_tol {
        out.push(map(lo, hi, x));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quadratic_root_is_solved_exactly_from_three_values() {
        let mut n = 0;
        let mut f = |x: Param| {
            n += 1;
            let x = x.x();
            (x - 0.3) * (x + 2.0)
        };
        let (fa, fb) = (f(Param::at(0.0)), f(Param::at(1.0)));
        let r = quadratic_root(&mut f, (0.0, fa), (1.0, fb), 1e-15);
        assert!((r.x() - 0.3).abs() < 1e-15, "{}", r.x());
        // The two ends, the midpoint and the check: no search.
        assert_eq!(n, 4);
    }

    #[test]
    fn a_monotone_run_finds_its_one_root_from_the_ends_and_a_bisection() {
        let br = [-1.0, -0.5, 0.0, 0.25, 1.0];
        let shape = Shape {
            monotone_outside: (-2.0, -2.0),
            quadratic_outside: (f64::NEG_INFINITY, f64::INFINITY),
            min_width: 0.0,
            samples: SAMPLES,
        };
        let mut n = 0;
        let mut f = |x: Param| {
            n += 1;
            let x = x.x();
            0.1 - x * x * x - x
        };
        let mut out = Roots::default();
        find_roots_piecewise(&mut f, None, &br, &shape, 1e-15, 1e-12, &mut out);
        assert_eq!(out.n, 1);
        let x = out.x[0].x();
        assert!((0.1 - x * x * x - x).abs() < 1e-15, "{x}");
        assert!((0.0..0.25).contains(&x));
        // No interior samples: the run's ends, two bisection points, then Brent (10 measured).
        assert!(n <= 12, "{n} evaluations");
        // With the slope, Newton's method refines it instead (3 slope evaluations measured).
        let mut n = 0;
        let mut ns = 0;
        let mut f = |x: Param| {
            n += 1;
            let x = x.x();
            0.1 - x * x * x - x
        };
        let mut fs = |x: Param| {
            ns += 1;
            let x = x.x();
            (0.1 - x * x * x - x, -3.0 * x * x - 1.0)
        };
        let mut out = Roots::default();
        find_roots_piecewise(&mut f, Some(&mut fs), &br, &shape, 1e-15, 1e-12, &mut out);
        assert_eq!(out.n, 1);
        let x = out.x[0].x();
        assert!((0.1 - x * x * x - x).abs() < 1e-15, "{x}");
        assert!(n <= 4 && ns <= 4, "{n} + {ns} evaluations");
    }

    #[test]
    fn brent_bounds_a_flat_then_steep_residual() {
        // Flat over most of the bracket, steep near the root: regula falsi needed 30-60
        // evaluations on such residuals of the fixtures (25 measured here).
        let mut n = 0;
        let mut g = |x: f64| {
            n += 1;
            (x - 0.99).tanh() * 1e-7 + if x > 0.99 { (x - 0.99) * 10.0 } else { 0.0 }
        };
        let (ga, gb) = (g(0.0), g(1.0));
        let r = bracketed_root(&mut g, 0.0, ga, 1.0, gb, 1e-22);
        assert!((r - 0.99).abs() < 1e-12, "{r}");
        assert!(n <= 30, "{n} evaluations");
    }

    #[test]
    fn newton_converges_quadratically_and_stops_at_the_resolution_of_x() {
        // A smooth residual: a handful of steps to full precision.
        let mut n = 0;
        let mut g = |x: f64| {
            n += 1;
            (x * x * x + x - 0.5, 3.0 * x * x + 1.0)
        };
        let r = newton_root(&mut g, 0.0, -0.5, 1.0, 1.5, 1e-300);
        assert!((r * r * r + r - 0.5).abs() <= 4.0 * f64::EPSILON, "{r}");
        assert!(n <= 7, "{n} evaluations");
        // A tolerance below the rounding of the residual can never be met: the solve ends
        // once the Newton step is below one ulp of x, not by bisecting to the end.
        let mut n = 0;
        let mut g = |x: f64| {
            n += 1;
            (0.058 * (x - 0.967_760_674_227_886), 0.058)
        };
        let r = newton_root(&mut g, 0.0, -0.056, 1.0, 0.0019, 1e-30);
        assert!((r - 0.967_760_674_227_886).abs() <= 4e-16, "{r}");
        assert!(n <= 4, "{n} evaluations");
        // A Newton step out of the bracket (an almost flat start) falls back to bisection.
        let mut g = |x: f64| {
            (
                (x - 0.9).powi(3) + 1e-3 * (x - 0.9),
                3.0 * (x - 0.9).powi(2) + 1e-3,
            )
        };
        let (ga, gb) = (g(0.0).0, g(1.0).0);
        let r = newton_root(&mut g, 0.0, ga, 1.0, gb, 1e-300);
        assert!((r - 0.9).abs() < 1e-12, "{r}");
    }

    #[test]
    fn newton_between_keeps_a_root_next_to_a_cusp_relatively_exact() {
        // The distance residual of a tiny rest-to-rest move: pd − |v|^1.5 on [−1, 0], its
        // root a few millionths from the cusp at 0. Measured from −1, u would carry only
        // 1e-16 absolutely (2e-11 of the root).
        let r: f64 = 5.5e-6;
        let pd = r.powf(1.5);
        let mut fs = |v: Param| {
            let x = -v.x();
            (pd - x.powf(1.5), 1.5 * x.sqrt())
        };
        let (fa, fb) = (pd - 1.0, pd);
        let root = newton_between(&mut fs, (-1.0, fa), (0.0, fb), 1e-15 * pd);
        assert!((root.x() + r).abs() <= 1e-14 * r, "{:e}", root.x() + r);
    }
}
