//! The sweep's plot, `robustness.{svg,png}`, drawn with plotters: success rate (%) against corruption
//! severity, one line per repair method (with its Wilson 95% interval as error bars), one panel per task and,
//! over several tasks, a last panel of the mean over tasks. The PNG is plotters' RGB buffer encoded with the
//! `png` crate; text uses the DejaVu Sans subset in harness/assets (no system font is looked up).

use crate::sweep_report::SweepReport;
use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::element::ErrorBar;
use plotters::prelude::*;
use std::path::Path;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans-subset.ttf");
const FAMILY: &str = "sans-serif";
const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// One point of a line: severity, success %, and the interval when there is one.
type Point = (f64, f64, Option<(f64, f64)>);

struct Panel {
    title: String,
    /// (repair, points in severity order).
    lines: Vec<(String, Vec<Point>)>,
}

fn panels(r: &SweepReport) -> Vec<Panel> {
    let mut tasks: Vec<(&str, &str)> = Vec::new();
    for c in &r.cells {
        if !tasks.iter().any(|t| t.0 == c.task) {
            tasks.push((&c.task, &c.task_abbr));
        }
    }
    let mut out: Vec<Panel> = tasks
        .iter()
        .map(|(t, abbr)| Panel {
            title: format!("{t} ({abbr})"),
            lines: r
                .depth_repairs
                .iter()
                .map(|rep| {
                    let pts = r
                        .cells
                        .iter()
                        .filter(|c| c.task == *t && &c.depth_repair == rep)
                        .map(|c| {
                            (
                                c.severity,
                                100.0 * c.success_rate,
                                Some((100.0 * c.wilson95[0], 100.0 * c.wilson95[1])),
                            )
                        })
                        .collect();
                    (rep.clone(), pts)
                })
                .collect(),
        })
        .collect();
    if tasks.len() > 1 {
        out.push(Panel {
            title: format!("mean over {} tasks", tasks.len()),
            lines: r
                .depth_repairs
                .iter()
                .map(|rep| {
                    (
                        rep.clone(),
                        r.mean_over_tasks
                            .iter()
                            .filter(|m| &m.depth_repair == rep)
                            .map(|m| (m.severity, 100.0 * m.mean_success_rate, None))
                            .collect(),
                    )
                })
                .collect(),
        });
    }
    out
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing the sweep plot: {e}")
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &SweepReport,
    panels: &[Panel],
    cols: usize,
) -> Result<()> {
    root.fill(&WHITE).map_err(err)?;
    // A python: policy's label is a path; its file and class name it well enough in a title.
    let label = r.label.rsplit('/').next().unwrap_or(&r.label);
    let title = format!(
        "{label}: success vs depth corruption ({} episodes per point, seed {})",
        r.episodes, r.seed
    );
    let body = root.titled(&title, (FAMILY, 16)).map_err(err)?;
    let rows = panels.len().div_ceil(cols);
    let areas = body.split_evenly((rows, cols));
    let sevs: Vec<f64> = r.depth_corruptions.iter().map(|c| c.0).collect();
    let (lo, hi) = sevs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let span = if hi > lo { hi - lo } else { 1.0 };
    let (x0, x1) = (lo - 0.06 * span, hi + 0.06 * span);
    let k = r.depth_repairs.len() as f64;
    for (area, p) in areas.iter().zip(panels) {
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, (FAMILY, 15))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(46)
            .build_cartesian_2d(x0..x1, 0f64..104f64)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(r.severity_axis.as_str())
            .y_desc("success %")
            .y_label_formatter(&|y| format!("{y:.0}"))
            .x_labels(sevs.len().clamp(2, 10))
            .x_label_formatter(&|x| {
                let s = format!("{x:.3}");
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            })
            .label_style((FAMILY, 11))
            .axis_desc_style((FAMILY, 12))
            .draw()
            .map_err(err)?;
        for (i, (name, pts)) in p.lines.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            // Lines side by side a little, so that equal rates and their intervals stay apart.
            let dx = (i as f64 - (k - 1.0) / 2.0) * 0.012 * span;
            chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|p| (p.0 + dx, p.1)),
                    colour.stroke_width(2),
                ))
                .map_err(err)?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
            chart
                .draw_series(
                    pts.iter()
                        .map(|p| Circle::new((p.0 + dx, p.1), 3, colour.filled())),
                )
                .map_err(err)?;
            chart
                .draw_series(pts.iter().filter_map(|p| {
                    p.2.map(|(l, h)| ErrorBar::new_vertical(p.0 + dx, l, p.1, h, colour.stroke_width(1), 6))
                }))
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FAMILY, 11))
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Writes `robustness.svg` and `robustness.png` into `dir`.
pub fn write_plots(r: &SweepReport, dir: &Path) -> Result<()> {
    plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
        .map_err(|_| anyhow!("the plot font in harness/assets is not a valid TrueType font"))?;
    let panels = panels(r);
    let cols = match panels.len() {
        0..=1 => 1,
        2..=4 => 2,
        5..=9 => 3,
        _ => 4,
    };
    let rows = panels.len().div_ceil(cols).max(1);
    let size = ((cols as u32 * 480).max(760), rows as u32 * 340 + 40);
    draw(
        &SVGBackend::new(&dir.join("robustness.svg"), size).into_drawing_area(),
        r,
        &panels,
        cols,
    )?;
    let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
    draw(
        &BitMapBackend::with_buffer(&mut buf, size).into_drawing_area(),
        r,
        &panels,
        cols,
    )?;
    let path = dir.join("robustness.png");
    let file = std::fs::File::create(&path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), size.0, size.1);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()?.write_image_data(&buf)?;
    Ok(())
}
