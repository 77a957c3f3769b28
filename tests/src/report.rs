//! Latency reports: percentile tables, JSON with the histograms, and an SVG plot of the
//! distributions (hand-written, so the harness needs no font stack).

use hdrhistogram::Histogram;
use serde_json::{Value, json};

/// One named distribution in ns.
#[derive(Debug)]
pub struct Series {
    /// Its name in tables and plots.
    pub name: String,
    /// The values, in ns.
    pub hist: Histogram<u64>,
}

/// The quantiles every table shows.
pub const QUANTILES: [(f64, &str); 4] =
    [(0.5, "p50"), (0.9, "p90"), (0.99, "p99"), (0.999, "p99.9")];

fn us(ns: u64) -> f64 {
    ns as f64 / 1e3
}

/// A fixed-width table: name, p50, p90, p99, p99.9, max (µs) and count.
pub fn table(series: &[&Series]) -> String {
    let mut out = format!(
        "{:<44} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}\n",
        "µs", "p50", "p90", "p99", "p99.9", "max", "count"
    );
    for s in series {
        let h = &s.hist;
        if h.is_empty() {
            out.push_str(&format!("{:<44} {:>9}\n", s.name, "no data"));
            continue;
        }
        out.push_str(&format!("{:<44}", s.name));
        for (q, _) in QUANTILES {
            out.push_str(&format!(" {:>9.2}", us(h.value_at_quantile(q))));
        }
        out.push_str(&format!(" {:>9.2} {:>9}\n", us(h.max()), h.len()));
    }
    out
}

/// The percentiles and the recorded buckets of one series, as JSON.
pub fn to_json(s: &Series) -> Value {
    let h = &s.hist;
    let mut q = serde_json::Map::new();
    if !h.is_empty() {
        for (p, name) in QUANTILES {
            q.insert(format!("{name}_us"), json!(us(h.value_at_quantile(p))));
        }
        q.insert("max_us".into(), json!(us(h.max())));
        q.insert("min_us".into(), json!(us(h.min())));
        q.insert("mean_us".into(), json!(h.mean() / 1e3));
    }
    let buckets: Vec<[u64; 2]> = h
        .iter_recorded()
        .map(|v| [v.value_iterated_to(), v.count_at_value()])
        .collect();
    json!({ "name": s.name, "count": h.len(), "percentiles": q, "histogram_ns": buckets })
}

/// `ours / floor` at a quantile, if both have data.
pub fn ratio(ours: &Series, floor: &Series, q: f64) -> Option<f64> {
    if ours.hist.is_empty() || floor.hist.is_empty() {
        return None;
    }
    let f = floor.hist.value_at_quantile(q) as f64;
    (f > 0.0).then(|| ours.hist.value_at_quantile(q) as f64 / f)
}

/// An SVG of the latency distributions: the value against `−log10(1 − quantile)` (so p50, p90,
/// p99, p99.9 are evenly spaced), log-scaled values, one line per series.
pub fn svg(title: &str, series: &[&Series]) -> String {
    let (w, h, ml, mr, mt, mb) = (900.0, 520.0, 70.0, 230.0, 40.0, 50.0);
    let pw = w - ml - mr;
    let ph = h - mt - mb;
    let xmax = 4.0; // up to p99.99
    let mut lo = f64::INFINITY;
    let mut hi: f64 = 0.0;
    for s in series.iter().filter(|s| !s.hist.is_empty()) {
        lo = lo.min(s.hist.min().max(1) as f64);
        hi = hi.max(s.hist.max() as f64);
    }
    if !lo.is_finite() {
        lo = 1.0;
        hi = 10.0;
    }
    let (llo, lhi) = (
        lo.log10().floor(),
        hi.log10().ceil().max(lo.log10().floor() + 1.0),
    );
    let x = |q: f64| ml + pw * ((-(1.0 - q).max(1e-4).log10()) / xmax).clamp(0.0, 1.0);
    let y = |v: f64| mt + ph * (1.0 - ((v.max(1.0).log10() - llo) / (lhi - llo)).clamp(0.0, 1.0));
    let colors = [
        "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    ];
    let mut out = format!(
        "<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' font-family='sans-serif' font-size='12'>\n\
         <rect width='100%' height='100%' fill='white'/>\n<text x='{ml}' y='24' font-size='15'>{title}</text>\n"
    );
    for d in (llo as i32)..=(lhi as i32) {
        let v = 10f64.powi(d);
        let yy = y(v);
        let label = if v >= 1e3 {
            format!("{} µs", v / 1e3)
        } else {
            format!("{v} ns")
        };
        out.push_str(&format!("<line x1='{ml}' x2='{}' y1='{yy}' y2='{yy}' stroke='#ddd'/><text x='{}' y='{}' text-anchor='end'>{label}</text>\n", ml + pw, ml - 6.0, yy + 4.0));
    }
    for (q, name) in [
        (0.0, "p0"),
        (0.9, "p90"),
        (0.99, "p99"),
        (0.999, "p99.9"),
        (0.9999, "p99.99"),
    ] {
        let xx = x(q);
        out.push_str(&format!("<line x1='{xx}' x2='{xx}' y1='{mt}' y2='{}' stroke='#ddd'/><text x='{xx}' y='{}' text-anchor='middle'>{name}</text>\n", mt + ph, mt + ph + 18.0));
    }
    for (i, s) in series.iter().enumerate() {
        if s.hist.is_empty() {
            continue;
        }
        let c = colors[i % colors.len()];
        let mut pts = String::new();
        for k in 0..=200 {
            let t = k as f64 / 200.0 * xmax;
            let q = 1.0 - 10f64.powf(-t);
            let v = s.hist.value_at_quantile(q.min(1.0)) as f64;
            pts.push_str(&format!("{:.1},{:.1} ", x(q), y(v)));
        }
        out.push_str(&format!(
            "<polyline fill='none' stroke='{c}' stroke-width='2' points='{pts}'/>\n"
        ));
        let ly = mt + 16.0 * i as f64 + 10.0;
        out.push_str(&format!("<line x1='{}' x2='{}' y1='{ly}' y2='{ly}' stroke='{c}' stroke-width='3'/><text x='{}' y='{}'>{}</text>\n", ml + pw + 10.0, ml + pw + 30.0, ml + pw + 36.0, ly + 4.0, s.name));
    }
    out.push_str("</svg>\n");
    out
}
