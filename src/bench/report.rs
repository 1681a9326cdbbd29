//! The bench's outputs: CSV (every row), a Markdown table (one output size), and a plot of
//! error against frame time with the Pareto front marked.

use std::path::Path;

use plotters::prelude::*;

use super::{BenchRow, Convergence};
use crate::metrics::EIGHT_BIT_FLOOR;
use crate::{Error, Result};

fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes every row as CSV.
pub fn write_csv(path: &Path, rows: &[BenchRow]) -> Result<()> {
    write_rows(path, rows)
}

/// Writes `rows` as CSV with a header.
pub fn write_rows<T: serde::Serialize>(path: &Path, rows: &[T]) -> Result<()> {
    let mut w = csv::Writer::from_path(path).map_err(|e| Error::Image {
        path: path.into(),
        message: e.to_string(),
    })?;
    for r in rows {
        w.serialize(r).map_err(|e| Error::Image {
            path: path.into(),
            message: e.to_string(),
        })?;
    }
    w.flush().map_err(io(path))
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "–".into(), |x| format!("{x:.digits$}"))
}

/// The rows of one output size as a Markdown table, with the convergence orders and the
/// Pareto-optimal configurations after it.
pub fn markdown(rows: &[BenchRow], orders: &[Convergence], size: (u32, u32), device: &str) -> String {
    let mut s = format!(
        "Output {}x{}, device: {device}. Times: median (quartiles) of submit-to-fence wall time, ms; \
         GPU: median of timestamp queries. Error: against the box-filtered exact sphere over all pixels \
         (RMSE and max in [0, 1], PSNR in dB, FLIP mean); shading RMSE: against the exact centre values on \
         the pixels both cover (1 sample only).\n\n",
        size.0, size.1
    );
    s += "| mode | stacks | samples | triangles | median ms | q1–q3 | GPU ms | above clear ms | first frame ms | RMSE | max | PSNR | FLIP | shading RMSE |\n";
    s += "|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for r in rows.iter().filter(|r| (r.width, r.height) == size) {
        if r.mode == "clear-only" {
            s += &format!(
                "| clear-only | – | {} | 0 | {:.2} | {:.2}–{:.2} | {} | – | – | – | – | – | – | – |\n",
                r.samples,
                r.median_ms,
                r.q1_ms,
                r.q3_ms,
                opt(r.gpu_median_ms, 2)
            );
            continue;
        }
        s += &format!(
            "| {} | {} | {} | {} | {:.2} | {:.2}–{:.2} | {} | {:.2} | {:.1} | {:.5} | {:.3} | {:.1} | {:.4} | {} |\n",
            r.mode,
            r.stacks,
            r.samples,
            r.triangles,
            r.median_ms,
            r.q1_ms,
            r.q3_ms,
            opt(r.gpu_median_ms, 2),
            r.median_ms - r.clear_only_ms,
            r.first_frame_ms,
            r.rmse,
            r.max_error,
            r.psnr,
            r.flip_mean,
            opt(r.shading_rmse, 5)
        );
    }
    let mine: Vec<&Convergence> = orders.iter().filter(|o| (o.width, o.height) == size).collect();
    if !mine.is_empty() {
        s += &format!(
            "\nFitted order of convergence of the shading RMSE with stacks (error ∝ stacks^−order), the 8-bit \
             floor ({EIGHT_BIT_FLOOR:.5}) removed in quadrature and points within twice it left out:\n\n| mode | order | stacks fitted |\n|---|---:|---|\n"
        );
        for o in mine {
            let st: Vec<String> = o.stacks.iter().map(|x| x.to_string()).collect();
            s += &format!("| {} | {:.2} | {} |\n", o.mode, o.order, st.join(", "));
        }
    }
    let front = pareto(rows, size);
    if !front.is_empty() {
        s += "\nPareto front (no configuration is both faster and more accurate):\n\n";
        for r in front {
            s += &format!(
                "- {} {} stacks {}x: {:.2} ms, RMSE {:.5}\n",
                r.mode, r.stacks, r.samples, r.median_ms, r.rmse
            );
        }
    }
    s
}

/// Writes [`markdown`] for every size measured.
pub fn write_markdown(path: &Path, rows: &[BenchRow], orders: &[Convergence], device: &str) -> Result<()> {
    let mut sizes: Vec<(u32, u32)> = rows.iter().map(|r| (r.width, r.height)).collect();
    sizes.dedup();
    let text: Vec<String> = sizes.iter().map(|&s| markdown(rows, orders, s, device)).collect();
    std::fs::write(path, text.join("\n\n")).map_err(io(path))
}

/// The configurations of `size` that no other beats on both time and error, by time.
pub fn pareto(rows: &[BenchRow], size: (u32, u32)) -> Vec<&BenchRow> {
    let mut pts: Vec<&BenchRow> = rows
        .iter()
        .filter(|r| (r.width, r.height) == size && r.mode != "clear-only" && r.rmse.is_finite())
        .collect();
    pts.sort_by(|a, b| a.median_ms.total_cmp(&b.median_ms));
    let mut best = f64::INFINITY;
    pts.into_iter()
        .filter(|r| {
            let keep = r.rmse < best;
            best = best.min(r.rmse);
            keep
        })
        .collect()
}

/// Plots RMSE against median frame time for one size as SVG: a curve per mode and sample
/// count through its tessellations, the Pareto front as a black step line. Text is left to
/// the viewer's sans-serif font, so nothing is embedded.
pub fn plot(path: &Path, rows: &[BenchRow], size: (u32, u32), device: &str) -> Result<()> {
    let err = |e: String| Error::Image {
        path: path.to_path_buf(),
        message: e,
    };
    let pts: Vec<&BenchRow> = rows
        .iter()
        .filter(|r| (r.width, r.height) == size && r.mode != "clear-only" && r.rmse > 0.0)
        .collect();
    if pts.is_empty() {
        return Err(err("nothing to plot".into()));
    }
    let (tmin, tmax) = pts
        .iter()
        .fold((f64::MAX, 0.0f64), |(a, b), r| (a.min(r.median_ms), b.max(r.median_ms)));
    let (emin, emax) = pts
        .iter()
        .fold((f64::MAX, 0.0f64), |(a, b), r| (a.min(r.rmse), b.max(r.rmse)));
    let root = SVGBackend::new(path, (1100, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("ashade: error against frame time, {}x{}, {device}", size.0, size.1),
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (tmin * 0.8..tmax * 1.25).log_scale(),
            (emin * 0.7..emax * 1.4).log_scale(),
        )
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("median frame time (ms, log)")
        .y_desc("RMSE against the exact sphere (log)")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    let mut series: Vec<(String, u32)> = pts.iter().map(|r| (r.mode.clone(), r.samples)).collect();
    series.dedup();
    series.sort();
    series.dedup();
    for (k, (mode, samples)) in series.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        let mut line: Vec<(f64, f64)> = pts
            .iter()
            .filter(|r| &r.mode == mode && r.samples == *samples)
            .map(|r| (r.median_ms, r.rmse))
            .collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        let label = if *samples > 1 {
            format!("{mode} {samples}x MSAA")
        } else {
            mode.clone()
        };
        chart
            .draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(3)));
        chart
            .draw_series(line.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(|e| err(e.to_string()))?;
    }
    let front: Vec<(f64, f64)> = pareto(rows, size).iter().map(|r| (r.median_ms, r.rmse)).collect();
    chart
        .draw_series(front.iter().map(|&p| Circle::new(p, 7, BLACK.stroke_width(2))))
        .map_err(|e| err(e.to_string()))?
        .label("Pareto front")
        .legend(|(x, y)| Circle::new((x + 9, y), 6, BLACK.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(front, BLACK.stroke_width(1)))
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))
}
