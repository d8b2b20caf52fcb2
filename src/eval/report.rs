//! The evaluation's human-readable report: one self-contained HTML file (inline CSS, plots
//! as inline SVG drawn here, no script, no network) that opens offline in any browser. The
//! page is `templates/eval/report.html`, compiled in, with `{{NAME}}` placeholders filled
//! from the [`EvalReport`]; the worst-subjects sheet is a PNG beside it, referenced by a
//! relative name, so the folder can be moved or zipped whole.

use super::real::{PhotoOutcome, ReferenceReport};
use super::{EvalReport, FitSummary, PooledStats, ViewSummary, WORST_FILE};
use crate::geometry::View;
use crate::model::Region;
use std::collections::BTreeMap;
use std::fmt::Write;

const TEMPLATE: &str = include_str!("../../templates/eval/report.html");
/// The page of a reference evaluation (real photos, no mesh).
const REFERENCE_TEMPLATE: &str = include_str!("../../templates/eval/reference.html");

/// Plot size, pixels: two plots side by side fit the page's 1100 px column.
const PLOT_W: f64 = 520.0;
/// Plot height, pixels.
const PLOT_H: f64 = 320.0;
/// Margins around the plot area (left for tick labels, bottom for the axis title).
const MARGIN: [f64; 4] = [52.0, 16.0, 20.0, 44.0]; // left, right, top, bottom
/// Height of one bar row in the per-point chart, pixels.
const BAR_ROW: f64 = 15.0;
/// Left margin of the per-point chart: room for the longest landmark name.
const POINT_LABEL_W: f64 = 190.0;

/// Colour per view (front blue, side orange: distinguishable for colour-blind readers).
fn view_colour(v: View) -> &'static str {
    match v {
        View::Front => "#2f6fdb",
        View::Side => "#e07b00",
    }
}

/// Colours of the fit sources: auto points, truth points.
const AUTO_COLOUR: &str = "#7a4fd6";
const TRUTH_COLOUR: &str = "#2a9d5b";

/// Escapes text for HTML and SVG.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "–".to_string(), |x| format!("{x:.digits$}"))
}

/// One axis: tick values, their decimals, the title.
struct Axis<'a> {
    ticks: Vec<f64>,
    digits: usize,
    label: &'a str,
}

/// An SVG plot frame: axes, ticks, grid and titles; returns the opening markup and the
/// coordinate mappers.
struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    xmax: f64,
    ymax: f64,
}

impl Frame {
    fn new(xmax: f64, ymax: f64) -> Self {
        Frame {
            x0: MARGIN[0],
            x1: PLOT_W - MARGIN[1],
            y0: PLOT_H - MARGIN[3],
            y1: MARGIN[2],
            xmax,
            ymax,
        }
    }
    fn x(&self, v: f64) -> f64 {
        self.x0 + (self.x1 - self.x0) * (v / self.xmax).clamp(0.0, 1.0)
    }
    fn y(&self, v: f64) -> f64 {
        self.y0 - (self.y0 - self.y1) * (v / self.ymax).clamp(0.0, 1.0)
    }
    fn axes(&self, out: &mut String, xa: &Axis, ya: &Axis) {
        let (xticks, xfmt, xlabel) = (&xa.ticks, xa.digits, xa.label);
        let (yticks, yfmt, ylabel) = (&ya.ticks, ya.digits, ya.label);
        for t in yticks {
            let y = self.y(*t);
            let _ = write!(
                out,
                r##"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#e6e9ef"/><text x="{:.1}" y="{:.1}" text-anchor="end">{t:.yfmt$}</text>"##,
                self.x0,
                self.x1,
                self.x0 - 6.0,
                y + 4.0
            );
        }
        for t in xticks {
            let x = self.x(*t);
            let _ = write!(
                out,
                r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#e6e9ef"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{t:.xfmt$}</text>"##,
                self.y0,
                self.y1,
                self.y0 + 15.0
            );
        }
        let _ = write!(
            out,
            r##"<line x1="{x0:.1}" y1="{y0:.1}" x2="{x1:.1}" y2="{y0:.1}" stroke="#667085"/><line x1="{x0:.1}" y1="{y0:.1}" x2="{x0:.1}" y2="{y1:.1}" stroke="#667085"/><text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text><text transform="translate(14 {:.1}) rotate(-90)" text-anchor="middle">{}</text>"##,
            0.5 * (self.x0 + self.x1),
            PLOT_H - 8.0,
            escape(xlabel),
            0.5 * (self.y0 + self.y1),
            escape(ylabel),
            x0 = self.x0,
            x1 = self.x1,
            y0 = self.y0,
            y1 = self.y1,
        );
    }
}

fn svg_open(w: f64, h: f64, title: &str) -> String {
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" role="img" aria-label="{}">"#,
        escape(title)
    )
}

fn figure(caption: &str, svg: &str) -> String {
    format!(
        "<figure><figcaption>{}</figcaption>{svg}</figure>",
        escape(caption)
    )
}

/// The smallest "round" number (1, 2, 2.5 or 5 times a power of ten) at or above `v`, so
/// the axes' ticks read as round numbers.
fn nice_max(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(v.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|m| *m >= v * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

fn ticks(max: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|k| max * k as f64 / n as f64).collect()
}

/// The CED curves of every view in one plot, with the failure threshold marked; `unit`
/// names what is counted (subject-views, photos).
pub fn ced_svg(detection: &BTreeMap<View, ViewSummary>, threshold: f64, unit: &str) -> String {
    let xmax = detection
        .values()
        .flat_map(|s| s.ced.last().map(|p| p[0]))
        .fold(0.0, f64::max)
        .max(threshold);
    let f = Frame::new(xmax, 1.0);
    let mut s = svg_open(PLOT_W, PLOT_H, "cumulative error distribution");
    f.axes(
        &mut s,
        &Axis {
            ticks: ticks(xmax, 5),
            digits: 2,
            label: "NME",
        },
        &Axis {
            ticks: ticks(1.0, 5),
            digits: 1,
            label: &format!("fraction of {unit}"),
        },
    );
    let x = f.x(threshold);
    let _ = write!(
        s,
        r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#b42318" stroke-dasharray="4 3"/><text x="{:.1}" y="{:.1}" fill="#b42318">{threshold}</text>"##,
        f.y0,
        f.y1,
        x + 3.0,
        f.y1 + 10.0,
    );
    for (k, (view, sum)) in detection.iter().enumerate() {
        // A step function: each sample holds until the next.
        let mut pts = String::new();
        let mut prev: Option<f64> = None;
        for p in &sum.ced {
            if let Some(py) = prev {
                let _ = write!(pts, "{:.1},{:.1} ", f.x(p[0]), f.y(py));
            }
            let _ = write!(pts, "{:.1},{:.1} ", f.x(p[0]), f.y(p[1]));
            prev = Some(p[1]);
        }
        let c = view_colour(*view);
        // Lower right: the curves rise at the left and run along the top.
        let ly = f.y0 - 40.0 + 16.0 * k as f64;
        let lx = f.x1 - 200.0;
        let _ = write!(
            s,
            r#"<polyline points="{pts}" fill="none" stroke="{c}" stroke-width="2"/><line x1="{lx:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{c}" stroke-width="3"/><text x="{:.1}" y="{ly:.1}">{view}: AUC@{threshold} {:.3}, fail {:.1}%</text>"#,
            ly - 4.0,
            lx + 18.0,
            ly - 4.0,
            lx + 22.0,
            sum.auc,
            100.0 * sum.failure_rate
        );
    }
    s.push_str("</svg>");
    s
}

/// Mean normalised error per point of one view as horizontal bars, threshold marked.
pub fn points_svg(view: View, sum: &ViewSummary, threshold: f64) -> String {
    let rows = sum.points.len().max(1) as f64;
    let h = MARGIN[2] + rows * BAR_ROW + MARGIN[3];
    let max = sum
        .points
        .values()
        .map(|p| p.mean_error)
        .fold(threshold * 1.25, f64::max);
    let max = nice_max(max);
    let x0 = POINT_LABEL_W;
    let x1 = PLOT_W - MARGIN[1] - 40.0;
    let sx = |v: f64| x0 + (x1 - x0) * (v / max).clamp(0.0, 1.0);
    let mut s = svg_open(PLOT_W, h, &format!("{view} per-point error"));
    for t in ticks(max, 4) {
        let x = sx(t);
        let _ = write!(
            s,
            r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#e6e9ef"/><text x="{x:.1}" y="{:.1}" text-anchor="middle">{t:.2}</text>"##,
            MARGIN[2],
            h - MARGIN[3],
            h - MARGIN[3] + 14.0
        );
    }
    let tx = sx(threshold);
    let _ = write!(
        s,
        r##"<line x1="{tx:.1}" y1="{:.1}" x2="{tx:.1}" y2="{:.1}" stroke="#b42318" stroke-dasharray="4 3"/><text x="{:.1}" y="{:.1}" text-anchor="middle">mean NME per point (misses count 1.0)</text>"##,
        MARGIN[2],
        h - MARGIN[3],
        0.5 * (x0 + x1),
        h - 8.0
    );
    for (i, (id, p)) in sum.points.iter().enumerate() {
        let y = MARGIN[2] + i as f64 * BAR_ROW;
        let miss = if p.misses > 0 {
            format!(" ({} missed)", p.misses)
        } else {
            String::new()
        };
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text><rect x="{x0:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{}"/><text x="{:.1}" y="{:.1}">{:.3}{}</text>"#,
            x0 - 6.0,
            y + BAR_ROW - 4.0,
            escape(&id.to_string()),
            y + 2.0,
            (sx(p.mean_error) - x0).max(0.5),
            BAR_ROW - 4.0,
            view_colour(view),
            sx(p.mean_error) + 4.0,
            y + BAR_ROW - 4.0,
            p.mean_error,
            escape(&miss)
        );
    }
    s.push_str("</svg>");
    s
}

/// Mean error per confidence band, both views grouped.
pub fn confidence_svg(detection: &BTreeMap<View, ViewSummary>) -> String {
    let bands = detection
        .values()
        .map(|s| s.confidence.bands.len())
        .max()
        .unwrap_or(0)
        .max(1);
    let ymax = detection
        .values()
        .flat_map(|s| s.confidence.bands.iter().filter_map(|b| b.mean_error))
        .fold(0.0, f64::max)
        .max(0.01);
    let ymax = nice_max(ymax * 1.1);
    let f = Frame::new(1.0, ymax);
    let mut s = svg_open(PLOT_W, PLOT_H, "error by confidence band");
    f.axes(
        &mut s,
        &Axis {
            ticks: ticks(1.0, bands),
            digits: 1,
            label: "detector confidence",
        },
        &Axis {
            ticks: ticks(ymax, 5),
            digits: 3,
            label: "mean NME of the band's points",
        },
    );
    let views = detection.len().max(1) as f64;
    let band_w = (f.x1 - f.x0) / bands as f64;
    let bar_w = band_w * 0.8 / views;
    for (k, (view, sum)) in detection.iter().enumerate() {
        for (b, band) in sum.confidence.bands.iter().enumerate() {
            let Some(e) = band.mean_error else { continue };
            let x = f.x0 + b as f64 * band_w + band_w * 0.1 + k as f64 * bar_w;
            let y = f.y(e);
            let _ = write!(
                s,
                r#"<rect x="{x:.1}" y="{y:.1}" width="{bar_w:.1}" height="{:.1}" fill="{}"><title>{view} {:.1}-{:.1}: {} points, mean {e:.4}</title></rect><text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
                f.y0 - y,
                view_colour(*view),
                band.from,
                band.to,
                band.count,
                x + 0.5 * bar_w,
                y - 3.0,
                band.count
            );
        }
        let ly = f.y1 + 12.0 + 16.0 * k as f64;
        let lx = f.x1 - 200.0;
        let _ = write!(
            s,
            r#"<rect x="{lx:.1}" y="{:.1}" width="12" height="10" fill="{}"/><text x="{:.1}" y="{ly:.1}">{view}: Spearman {}</text>"#,
            ly - 9.0,
            view_colour(*view),
            lx + 16.0,
            fmt_opt(sum.confidence.spearman, 3)
        );
    }
    s.push_str("</svg>");
    s
}

fn fit_rows(fit: &FitSummary) -> Vec<(String, PooledStats)> {
    let mut rows: Vec<(String, PooledStats)> = fit
        .facemask
        .iter()
        .map(|s| ("facemask".to_string(), *s))
        .collect();
    for r in [
        Region::Eyes,
        Region::Nose,
        Region::Mouth,
        Region::Outline,
        Region::Other,
    ] {
        if let Some(s) = fit.regions.get(&r) {
            rows.push((region_name(r).to_string(), *s));
        }
    }
    rows
}

fn region_name(r: Region) -> &'static str {
    match r {
        Region::Eyes => "eyes",
        Region::Nose => "nose",
        Region::Mouth => "mouth",
        Region::Outline => "outline",
        Region::Other => "other",
    }
}

/// RMSE per region, from auto and from truth landmarks side by side.
pub fn fit_svg(auto: &FitSummary, truth: &FitSummary) -> String {
    let a = fit_rows(auto);
    let t = fit_rows(truth);
    let names: Vec<String> =
        t.iter()
            .chain(&a)
            .map(|(n, _)| n.clone())
            .fold(Vec::new(), |mut v, n| {
                if !v.contains(&n) {
                    v.push(n);
                }
                v
            });
    let ymax = a
        .iter()
        .chain(&t)
        .map(|(_, s)| s.rmse_mm)
        .fold(0.5, f64::max);
    let ymax = nice_max(ymax * 1.1);
    let f = Frame::new(names.len().max(1) as f64, ymax);
    let mut s = svg_open(PLOT_W, PLOT_H, "fit RMSE per region");
    f.axes(
        &mut s,
        &Axis {
            ticks: Vec::new(),
            digits: 0,
            label: "region",
        },
        &Axis {
            ticks: ticks(ymax, 5),
            digits: 2,
            label: "vertex RMSE, mm",
        },
    );
    let group = (f.x1 - f.x0) / names.len().max(1) as f64;
    let bar = group * 0.35;
    for (i, n) in names.iter().enumerate() {
        let gx = f.x0 + i as f64 * group;
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            gx + 0.5 * group,
            f.y0 + 15.0,
            escape(n)
        );
        for (k, (rows, colour)) in [(&a, AUTO_COLOUR), (&t, TRUTH_COLOUR)].iter().enumerate() {
            let Some((_, st)) = rows.iter().find(|(m, _)| m == n) else {
                continue;
            };
            let x = gx + group * 0.15 + k as f64 * bar;
            let y = f.y(st.rmse_mm);
            let _ = write!(
                s,
                r#"<rect x="{x:.1}" y="{y:.1}" width="{bar:.1}" height="{:.1}" fill="{colour}"/><text x="{:.1}" y="{:.1}" text-anchor="middle">{:.2}</text>"#,
                f.y0 - y,
                x + 0.5 * bar,
                y - 3.0,
                st.rmse_mm
            );
        }
    }
    for (k, (label, colour)) in [
        ("from detected points", AUTO_COLOUR),
        ("from truth points", TRUTH_COLOUR),
    ]
    .iter()
    .enumerate()
    {
        let ly = f.y1 + 12.0 + 16.0 * k as f64;
        let lx = f.x1 - 170.0;
        let _ = write!(
            s,
            r#"<rect x="{lx:.1}" y="{:.1}" width="12" height="10" fill="{colour}"/><text x="{:.1}" y="{ly:.1}">{label}</text>"#,
            ly - 9.0,
            lx + 16.0
        );
    }
    s.push_str("</svg>");
    s
}

fn card(label: &str, value: &str) -> String {
    format!(
        "<div class=\"card\"><span class=\"muted\">{}</span><b>{}</b></div>",
        escape(label),
        escape(value)
    )
}

fn detection_table(detection: &BTreeMap<View, ViewSummary>, unit: &str) -> String {
    let mut s = format!("<table><tr><th>view</th><th>{}</th><th>refused</th><th>NME mean</th><th>NME median</th><th>failure rate</th><th>AUC</th><th>Spearman (conf., error)</th></tr>", escape(unit));
    for (v, d) in detection {
        let _ = write!(
            s,
            "<tr><td>{v}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.1}%</td><td>{:.3}</td><td>{}</td></tr>",
            d.count,
            d.refused,
            fmt_opt(d.nme_mean, 4),
            fmt_opt(d.nme_median, 4),
            100.0 * d.failure_rate,
            d.auc,
            fmt_opt(d.confidence.spearman, 3)
        );
    }
    s.push_str("</table>");
    s
}

fn fit_table(r: &EvalReport) -> String {
    let mut s = String::from("<table><tr><th>region</th><th colspan=3>from detected points: RMSE / median / max, mm</th><th colspan=3>from truth points: RMSE / median / max, mm</th></tr>");
    let a = fit_rows(&r.fit.auto);
    let t = fit_rows(&r.fit.truth);
    let cell = |rows: &[(String, PooledStats)], n: &str| {
        rows.iter().find(|(m, _)| m == n).map_or_else(
            || "<td>–</td><td>–</td><td>–</td>".to_string(),
            |(_, st)| {
                format!(
                    "<td>{:.2}</td><td>{:.2}</td><td>{:.2}</td>",
                    st.rmse_mm, st.median_mm, st.max_mm
                )
            },
        )
    };
    for (n, _) in &t {
        let _ = write!(
            s,
            "<tr><td>{}</td>{}{}</tr>",
            escape(n),
            cell(&a, n),
            cell(&t, n)
        );
    }
    let _ = write!(
        s,
        "<tr><td>subjects measured / failed</td><td colspan=3>{} / {}</td><td colspan=3>{} / {}</td></tr><tr><td>mean alignment scale</td><td colspan=3>{}</td><td colspan=3>{}</td></tr></table>",
        r.fit.auto.measured,
        r.fit.auto.failed,
        r.fit.truth.measured,
        r.fit.truth.failed,
        fmt_opt(r.fit.auto.alignment_scale_mean, 4),
        fmt_opt(r.fit.truth.alignment_scale_mean, 4)
    );
    s
}

fn worst_section(r: &EvalReport, sheet: bool) -> String {
    if r.worst.is_empty() {
        return "<p>No subject was scored.</p>".into();
    }
    let mut s = String::from("<table><tr><th>rank</th><th>subject</th><th>front NME</th><th>side NME</th><th>fit RMSE from detected points, mm</th></tr>");
    for (i, id) in r.worst.iter().enumerate() {
        let Some(sub) = r.subjects.iter().find(|x| &x.id == id) else {
            continue;
        };
        let nme = |v: View| match sub.views.get(&v) {
            Some(rec) => rec
                .score
                .nme
                .map_or_else(|| "refused".to_string(), |x| format!("{x:.4}")),
            None => "–".to_string(),
        };
        let fit = match &sub.fit_auto {
            Some(super::FitOutcome::Measured(a)) => format!("{:.2}", a.facemask.rmse_mm),
            Some(super::FitOutcome::Failed(m)) => format!("failed: {m}"),
            None => "–".into(),
        };
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            i + 1,
            escape(id),
            nme(View::Front),
            nme(View::Side),
            escape(&fit)
        );
    }
    s.push_str("</table>");
    if sheet {
        let _ = write!(
            s,
            "<p class=\"muted\">Left to right, top to bottom, in the table's order (front, side).</p><img class=\"sheet\" src=\"{WORST_FILE}\" alt=\"worst subjects with their overlays\">"
        );
    }
    s
}

/// The detection plots both reports show.
struct DetectionFigures {
    ced: String,
    points: String,
    conf: String,
}

/// The CED, per-point and confidence plots of `detection`; `unit` names what is counted
/// and what a refusal refuses ("subject-views" and "views", or "photos" twice).
fn detection_figures(
    detection: &BTreeMap<View, ViewSummary>,
    threshold: f64,
    (unit, refused): (&str, &str),
) -> DetectionFigures {
    let ced = figure(
        &format!("Fraction of {unit} with NME at or below x (refused {refused} never reach 1)"),
        &ced_svg(detection, threshold, unit),
    );
    let points = detection
        .iter()
        .map(|(v, d)| {
            figure(
                &format!("{v}: mean NME per point over {} {unit}", d.count),
                &points_svg(*v, d, threshold),
            )
        })
        .collect();
    let conf = figure(
        "Mean error of placed points by the detector's confidence (numbers: points per band)",
        &confidence_svg(detection),
    );
    DetectionFigures { ced, points, conf }
}

/// The HTML report of `r`; `sheet` says whether `worst.png` was written beside it.
pub fn html(r: &EvalReport, sheet: bool) -> String {
    let mut cards = String::new();
    for (v, d) in &r.detection {
        cards.push_str(&card(&format!("{v} NME median"), &fmt_opt(d.nme_median, 4)));
        cards.push_str(&card(
            &format!("{v} failure @{}", r.failure_threshold),
            &format!("{:.1}%", 100.0 * d.failure_rate),
        ));
    }
    for (label, f) in [
        ("fit RMSE, detected pts", &r.fit.auto),
        ("fit RMSE, truth pts", &r.fit.truth),
    ] {
        cards.push_str(&card(
            label,
            &f.facemask
                .map_or_else(|| "–".into(), |s| format!("{:.2} mm", s.rmse_mm)),
        ));
    }
    let DetectionFigures { ced, points, conf } = detection_figures(
        &r.detection,
        r.failure_threshold,
        ("subject-views", "views"),
    );
    let fit = figure(
        "Facemask vertex RMSE per region, pooled over subjects",
        &fit_svg(&r.fit.auto, &r.fit.truth),
    );
    let conventions: String = r
        .conventions
        .iter()
        .map(|(k, v)| format!("<li><b>{}</b>: {}</li>", escape(k), escape(v)))
        .collect();
    let subjects = format!(
        "{} subjects evaluated, {} failed, {} skipped (no truth file)",
        r.subjects_evaluated,
        r.subjects_failed,
        r.skipped.len()
    );
    let timings = format!(
        "Ran in {:.1} s on {} worker threads.",
        r.timings.total_s, r.timings.jobs
    );
    TEMPLATE
        .replace("{{SET}}", &escape(&r.set))
        .replace("{{SUBJECTS}}", &escape(&subjects))
        .replace("{{CARDS}}", &cards)
        .replace("{{CED}}", &ced)
        .replace(
            "{{DETECTION_TABLE}}",
            &detection_table(&r.detection, "subject-views"),
        )
        .replace("{{POINTS}}", &points)
        .replace("{{CONFIDENCE}}", &conf)
        .replace("{{FIT}}", &fit)
        .replace("{{FIT_TABLE}}", &fit_table(r))
        .replace("{{WORST}}", &worst_section(r, sheet))
        .replace("{{CONVENTIONS}}", &conventions)
        .replace("{{TIMINGS}}", &escape(&timings))
}

/// The per-person table: each view's people figures.
fn people_table(r: &ReferenceReport) -> String {
    let mut s = String::from("<table><tr><th>view</th><th>people</th><th>refused</th><th>NME mean</th><th>NME median</th><th>failure rate</th><th>AUC</th></tr>");
    for (v, p) in &r.people {
        let _ = write!(
            s,
            "<tr><td>{v}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.1}%</td><td>{:.3}</td></tr>",
            p.count,
            p.refused,
            fmt_opt(p.stats.nme_mean, 4),
            fmt_opt(p.stats.nme_median, 4),
            100.0 * p.stats.failure_rate,
            p.stats.auc
        );
    }
    s.push_str("</table>");
    s
}

/// Per view, each point's mean and median error and its confidence-error Spearman across
/// the photos.
fn points_table(detection: &BTreeMap<View, ViewSummary>) -> String {
    let mut s = String::from("<table><tr><th>view</th><th>point</th><th>photos</th><th>mean</th><th>median</th><th>missed</th><th>Spearman (conf., error)</th></tr>");
    for (v, d) in detection {
        for (id, p) in &d.points {
            let _ = write!(
                s,
                "<tr><td>{v}</td><td>{}</td><td>{}</td><td>{:.4}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                escape(&id.to_string()),
                p.count,
                p.mean_error,
                fmt_opt(p.median_error, 4),
                p.misses,
                fmt_opt(p.spearman, 3)
            );
        }
    }
    s.push_str("</table>");
    s
}

/// Every photo, worst first: view, person, NME or why it has none, and for sides the facing.
fn photos_table(r: &ReferenceReport, sheet: bool) -> String {
    let mut order: Vec<_> = r.photos.iter().collect();
    order.sort_by(|a, b| b.badness().total_cmp(&a.badness()).then(a.id.cmp(&b.id)));
    let mut s = String::new();
    if sheet {
        let _ = write!(
            s,
            "<p class=\"muted\">The {} worst, left to right, top to bottom, in the table's order.</p><img class=\"sheet\" src=\"{WORST_FILE}\" alt=\"worst photos with their overlays\">",
            r.worst.len()
        );
    }
    s.push_str("<table><tr><th>photo</th><th>view</th><th>person</th><th>NME</th><th>facing (reference / read)</th></tr>");
    for p in order {
        let nme = match (p.outcome, p.record.score.nme) {
            (_, Some(x)) => format!("{x:.4}"),
            (PhotoOutcome::NoFace, None) => "no face found".into(),
            (_, None) => format!("not read: {}", p.error.as_deref().unwrap_or_default()),
        };
        let name = |f: Option<crate::geometry::Facing>| {
            f.map_or("–".to_string(), |f| format!("{f:?}").to_lowercase())
        };
        let facing = match p.view {
            View::Side => format!("{} / {}", name(p.facing_reference), name(p.facing_read)),
            View::Front => String::new(),
        };
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&p.id),
            p.view,
            escape(&p.person),
            escape(&nme),
            facing
        );
    }
    s.push_str("</table>");
    s
}

/// The operator loop's figures (`--operator`) as a table, or nothing.
fn operator_html(r: &ReferenceReport) -> String {
    let Some(op) = &r.operator else {
        return String::new();
    };
    let rows: String = op
        .views
        .iter()
        .map(|(v, e)| {
            let dist: Vec<String> = e
                .distribution
                .iter()
                .map(|(k, n)| format!("{k}: {n}"))
                .collect();
            format!(
                "<tr><td>{v}</td><td>{}</td><td>{} of {}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                e.target,
                e.converged,
                e.photos,
                fmt_opt(e.mean, 2),
                fmt_opt(e.median, 1),
                e.needing_none,
                escape(&dist.join(", "))
            )
        })
        .collect();
    format!(
        "<h2>Operator effort</h2><p>Manual points a careful operator places (the worst point at its reference, then re-detection) until the view's NME is within the target, at most {}.</p><table><tr><th>view</th><th>target NME</th><th>reached</th><th>mean</th><th>median</th><th>needing none</th><th>photos per count</th></tr>{rows}</table>",
        op.config.max_points
    )
}

/// The HTML report of a reference evaluation; `sheet` says whether `worst.png` was
/// written beside it.
pub fn reference_html(r: &ReferenceReport, sheet: bool) -> String {
    let mut cards = String::new();
    for (v, d) in &r.detection {
        cards.push_str(&card(&format!("{v} NME median"), &fmt_opt(d.nme_median, 4)));
        cards.push_str(&card(
            &format!("{v} failure @{}", r.failure_threshold),
            &format!("{:.1}%", 100.0 * d.failure_rate),
        ));
        if let Some(p) = r.people.get(v) {
            cards.push_str(&card(
                &format!("{v} per person, mean"),
                &fmt_opt(p.stats.nme_mean, 4),
            ));
        }
    }
    let DetectionFigures { ced, points, conf } =
        detection_figures(&r.detection, r.failure_threshold, ("photos", "photos"));
    let conventions: String = r
        .conventions
        .iter()
        .map(|(k, v)| format!("<li><b>{}</b>: {}</li>", escape(k), escape(v)))
        .collect();
    let subjects = format!(
        "{} photos of {} people, {} could not be read",
        r.photos_evaluated, r.people_evaluated, r.photos_failed
    );
    let facing = r.facing.as_ref().map_or_else(String::new, |f| {
        format!(
            "<p>Side photos read facing the reference's way: {} of {}.</p>",
            f.right, f.read
        )
    });
    let facing = facing + &operator_html(r);
    let timings = format!(
        "Ran in {:.1} s on {} worker threads.",
        r.timings.total_s, r.timings.jobs
    );
    REFERENCE_TEMPLATE
        .replace("{{SET}}", &escape(&r.reference))
        .replace("{{SUBJECTS}}", &escape(&subjects))
        .replace("{{CARDS}}", &cards)
        .replace("{{CED}}", &ced)
        .replace(
            "{{DETECTION_TABLE}}",
            &detection_table(&r.detection, "photos"),
        )
        .replace("{{PEOPLE_TABLE}}", &people_table(r))
        .replace("{{FACING}}", &facing)
        .replace("{{POINTS}}", &points)
        .replace("{{POINTS_TABLE}}", &points_table(&r.detection))
        .replace("{{CONFIDENCE}}", &conf)
        .replace("{{PHOTOS}}", &photos_table(r, sheet))
        .replace("{{CONVENTIONS}}", &conventions)
        .replace("{{TIMINGS}}", &escape(&timings))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_maxima_are_rounded_up_to_round_numbers() {
        assert_eq!(nice_max(0.43), 0.5);
        assert_eq!(nice_max(0.08), 0.1);
        assert_eq!(nice_max(1.0), 1.0);
        assert_eq!(nice_max(16.3), 20.0);
        assert_eq!(nice_max(0.0), 1.0);
    }

    #[test]
    fn text_is_escaped_for_html() {
        assert_eq!(
            escape("<a href=\"x\">&</a>"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&lt;/a&gt;"
        );
    }

    #[test]
    fn every_placeholder_of_the_template_is_filled() {
        let r = super::super::summarise(
            std::path::Path::new("set<1>"),
            Vec::new(),
            &[],
            3,
            super::super::Timings {
                total_s: 0.0,
                jobs: 1,
                subject_ms: BTreeMap::new(),
            },
        );
        let page = html(&r, false);
        assert!(!page.contains("{{"), "unfilled placeholder");
        assert!(page.contains("set&lt;1&gt;"));
        assert!(page.contains("<svg"));
    }

    #[test]
    fn every_placeholder_of_the_reference_template_is_filled() {
        let r = super::super::real::summarise_photos(
            std::path::Path::new("ref<1>.json"),
            Vec::new(),
            3,
            super::super::Timings {
                total_s: 0.0,
                jobs: 1,
                subject_ms: BTreeMap::new(),
            },
        );
        let page = reference_html(&r, false);
        assert!(!page.contains("{{"), "unfilled placeholder");
        assert!(page.contains("ref&lt;1&gt;.json"));
        assert!(!page.contains("Fit accuracy"), "no mesh, no fit section");
    }
}
