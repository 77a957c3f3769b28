//! A minimal SVG writer with data panels: axes, ticks, polylines, circles, markers.
//!
//! Hand-written so the workspace needs no font stack: the text is SVG `<text>`, which the
//! viewer renders with its own fonts.

use std::fmt::Write;

/// An SVG document under construction.
#[derive(Debug)]
pub struct Svg {
    body: String,
    width: f64,
    height: f64,
}

/// Colours of the series, in order.
pub const PALETTE: [&str; 6] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#17becf",
];
/// The colour of limit lines.
pub const LIMIT: &str = "#d62728";
/// The colour of the handoff marker.
pub const HANDOFF: &str = "#e377c2";

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

impl Svg {
    /// An empty white document of `width` x `height` px.
    pub fn new(width: f64, height: f64) -> Svg {
        let mut body = String::new();
        let _ = write!(
            body,
            r#"<rect x="0" y="0" width="{width}" height="{height}" fill="white"/>"#
        );
        Svg {
            body,
            width,
            height,
        }
    }

    /// Text at a pixel position.
    pub fn text(&mut self, x: f64, y: f64, size: f64, anchor: &str, s: &str) {
        let _ = write!(
            self.body,
            r#"<text x="{x:.1}" y="{y:.1}" font-family="sans-serif" font-size="{size}" text-anchor="{anchor}">{}</text>"#,
            esc(s)
        );
    }

    fn raw(&mut self, s: &str) {
        self.body.push_str(s);
    }

    /// The finished document.
    pub fn finish(self) -> String {
        format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">{b}</svg>
"#,
            w = self.width,
            h = self.height,
            b = self.body
        )
    }
}

/// A rectangle of the document that maps data coordinates to pixels.
#[derive(Debug, Clone, Copy)]
pub struct Panel {
    /// Left edge, px.
    pub x: f64,
    /// Top edge, px.
    pub y: f64,
    /// Width, px.
    pub w: f64,
    /// Height, px.
    pub h: f64,
    /// Data range on x.
    pub xr: (f64, f64),
    /// Data range on y.
    pub yr: (f64, f64),
}

/// A "nice" tick step for a range: 1, 2 or 5 times a power of ten, about 5 ticks.
pub fn tick_step(lo: f64, hi: f64) -> f64 {
    let span = (hi - lo).abs().max(1e-12);
    let raw = span / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let k = if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    };
    k * p
}

/// The range of `values` widened by 5 % (and made non-empty).
pub fn range_of(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9 + lo.abs().max(hi.abs()) * 1e-6);
    (lo - pad, hi + pad)
}

impl Panel {
    /// Pixel x of data `x`.
    pub fn px(&self, x: f64) -> f64 {
        self.x + (x - self.xr.0) / (self.xr.1 - self.xr.0) * self.w
    }

    /// Pixel y of data `y` (up is up).
    pub fn py(&self, y: f64) -> f64 {
        self.y + self.h - (y - self.yr.0) / (self.yr.1 - self.yr.0) * self.h
    }

    /// The frame, ticks with labels, a title and axis labels.
    pub fn axes(&self, svg: &mut Svg, title: &str, xlabel: &str, ylabel: &str) {
        svg.raw(&format!(
            r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#444" stroke-width="0.8"/>"##,
            self.x, self.y, self.w, self.h
        ));
        svg.text(self.x + self.w / 2.0, self.y - 6.0, 12.0, "middle", title);
        svg.text(
            self.x + self.w / 2.0,
            self.y + self.h + 28.0,
            10.0,
            "middle",
            xlabel,
        );
        let (cx, cy) = (self.x - 44.0, self.y + self.h / 2.0);
        svg.raw(&format!(
            r#"<text x="{cx:.1}" y="{cy:.1}" font-family="sans-serif" font-size="10" text-anchor="middle" transform="rotate(-90 {cx:.1} {cy:.1})">{}</text>"#,
            esc(ylabel)
        ));
        for (axis, (lo, hi)) in [(0, self.xr), (1, self.yr)] {
            let step = tick_step(lo, hi);
            let mut v = (lo / step).ceil() * step;
            let mut n = 0;
            while v <= hi && n < 20 {
                let label = format_tick(v, step);
                if axis == 0 {
                    let x = self.px(v);
                    svg.raw(&format!(
                        r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#eee"/>"##,
                        self.y,
                        self.y + self.h
                    ));
                    svg.text(x, self.y + self.h + 13.0, 9.0, "middle", &label);
                } else {
                    let y = self.py(v);
                    svg.raw(&format!(
                        r##"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#eee"/>"##,
                        self.x,
                        self.x + self.w
                    ));
                    svg.text(self.x - 4.0, y + 3.0, 9.0, "end", &label);
                }
                v += step;
                n += 1;
            }
        }
    }

    /// A polyline through `(x, y)` points, clipped to the panel's y range.
    pub fn polyline(
        &self,
        svg: &mut Svg,
        pts: &[(f64, f64)],
        colour: &str,
        width: f64,
        dash: bool,
    ) {
        if pts.len() < 2 {
            return;
        }
        let mut d = String::with_capacity(pts.len() * 14);
        for (x, y) in pts {
            let yy = self.py(y.clamp(self.yr.0, self.yr.1));
            let _ = write!(d, "{:.1},{:.1} ", self.px(*x), yy);
        }
        let dash = if dash {
            r#" stroke-dasharray="5,3""#
        } else {
            ""
        };
        svg.raw(&format!(
            r#"<polyline points="{d}" fill="none" stroke="{colour}" stroke-width="{width}"{dash}/>"#
        ));
    }

    /// A horizontal line at data `y` (a limit), if it is in range.
    pub fn hline(&self, svg: &mut Svg, y: f64, colour: &str) {
        if y >= self.yr.0 && y <= self.yr.1 {
            self.polyline(svg, &[(self.xr.0, y), (self.xr.1, y)], colour, 1.0, true);
        }
    }

    /// A vertical line at data `x` with a label at the top.
    pub fn vline(&self, svg: &mut Svg, x: f64, colour: &str, label: &str) {
        if x < self.xr.0 || x > self.xr.1 {
            return;
        }
        let px = self.px(x);
        svg.raw(&format!(
            r#"<line x1="{px:.1}" y1="{:.1}" x2="{px:.1}" y2="{:.1}" stroke="{colour}" stroke-width="1.2"/>"#,
            self.y,
            self.y + self.h
        ));
        if !label.is_empty() {
            svg.text(px + 3.0, self.y + 11.0, 9.0, "start", label);
        }
    }

    /// A circle of data radius `r` (the panel must have equal scales for a true circle).
    pub fn circle(&self, svg: &mut Svg, c: (f64, f64), r: f64, colour: &str, fill: &str) {
        let rp = r / (self.xr.1 - self.xr.0) * self.w;
        svg.raw(&format!(
            r#"<circle cx="{:.1}" cy="{:.1}" r="{rp:.1}" fill="{fill}" stroke="{colour}" stroke-width="1"/>"#,
            self.px(c.0),
            self.py(c.1)
        ));
    }

    /// A small legend in the top-right corner.
    pub fn legend(&self, svg: &mut Svg, entries: &[(&str, &str)]) {
        for (i, (colour, name)) in entries.iter().enumerate() {
            let y = self.y + 12.0 + 12.0 * i as f64;
            let x = self.x + self.w - 110.0;
            svg.raw(&format!(
                r#"<line x1="{x:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-width="2"/>"#,
                y - 3.0,
                x + 14.0,
                y - 3.0
            ));
            svg.text(x + 18.0, y, 9.0, "start", name);
        }
    }
}

fn format_tick(v: f64, step: f64) -> String {
    let v = if v.abs() < step * 1e-6 { 0.0 } else { v };
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-3) {
        format!("{v:.1e}")
    } else {
        format!("{v:.decimals$}")
    }
}

/// Keeps at most about `2 * buckets` points: the minimum and maximum of each bucket in
/// order, so spikes (jerk at segment switches) survive the thinning.
pub fn decimate(pts: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    if pts.len() <= 2 * buckets.max(1) {
        return pts.to_vec();
    }
    let per = pts.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for chunk in pts.chunks(per) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_spikes_and_ticks_are_nice() {
        let mut pts: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, 0.0)).collect();
        pts[7777].1 = 50.0;
        pts[1234].1 = -3.0;
        let d = decimate(&pts, 100);
        assert!(d.len() <= 200);
        assert!(d.contains(&(7777.0, 50.0)) && d.contains(&(1234.0, -3.0)));
        assert_eq!(tick_step(0.0, 6.5), 1.0);
        assert_eq!(tick_step(-0.02, 0.02), 0.01);
        assert_eq!(format_tick(0.30000000000000004, 0.1), "0.3");
    }
}
