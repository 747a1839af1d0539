//! Run time against error: the points of a knob sweep, their Pareto front, and the CSV and PNG
//! outputs.

#[cfg(feature = "plot")]
use crate::error::Error;
use crate::error::Result;
use std::path::Path;

/// One run of a sweep: the knob's value, the median wall time and the measured error.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SweepPoint {
    pub value: f64,
    pub seconds: f64,
    pub error: f64,
}

/// Marks the points on the Pareto front of (time, error), both minimised: a point is on it when
/// no other point is at least as good in both and strictly better in one. Non-finite points are
/// never on it. O(n log n).
pub fn pareto_front(points: &[SweepPoint]) -> Vec<bool> {
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].seconds.is_finite() && points[i].error.is_finite())
        .collect();
    order.sort_by(|&i, &j| {
        let (a, b) = (&points[i], &points[j]);
        a.seconds
            .total_cmp(&b.seconds)
            .then(a.error.total_cmp(&b.error))
    });
    let mut on = vec![false; points.len()];
    let mut best = f64::INFINITY;
    let mut k = 0;
    while k < order.len() {
        // points with equal time: only those with the group's least error can be on the front
        let t = points[order[k]].seconds;
        let group_min = points[order[k]].error;
        let mut g = k;
        while g < order.len() && points[order[g]].seconds == t {
            let p = &points[order[g]];
            on[order[g]] = p.error == group_min && p.error < best;
            g += 1;
        }
        best = best.min(group_min);
        k = g;
    }
    on
}

/// Writes the sweep as CSV: `knob,value,seconds,error,pareto`, atomically.
///
/// # Errors
/// Those of [`crate::io::write_bytes`].
pub fn write_csv(path: &Path, knob: &str, points: &[SweepPoint]) -> Result<()> {
    let front = pareto_front(points);
    let mut s = String::from("knob,value,seconds,error,pareto\n");
    for (p, f) in points.iter().zip(front) {
        s.push_str(&format!(
            "{knob},{},{:e},{:e},{}\n",
            p.value, p.seconds, p.error, f as u8
        ));
    }
    crate::io::write_bytes(path, s.as_bytes())
}

/// A short tick label: three significant digits at most, trailing zeros dropped, plain
/// decimals for magnitudes in [10⁻³, 10⁴) and `me±x` otherwise (`0.3`, `25`, `1e-5`,
/// `2.5e-7`), so a label never shows the binary rounding of its value
/// (`0.30000000000000004`).
pub fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let sci = format!("{v:.2e}"); // "3.00e-1"
    let Some((mant, exp)) = sci.split_once('e') else {
        return sci;
    };
    let exp: i32 = exp.parse().unwrap_or(0);
    if (-3..4).contains(&exp) {
        // the value rounded to three significant digits, printed in its shortest form
        let r: f64 = sci.parse().unwrap_or(v);
        format!("{r}")
    } else {
        let mant = mant.trim_end_matches('0').trim_end_matches('.');
        format!("{mant}e{exp}")
    }
}

/// Plots error against time (log–log) with the Pareto front joined, as an 800×600 PNG,
/// atomically. Text is set in the embedded font ([`crate::oracle::font`]); tick labels by
/// [`tick_label`]; each point is labelled `knob=value` beside it.
///
/// # Errors
/// [`Error::Unsupported`] when no point has a positive finite time and error; [`Error::Format`]
/// when the plot cannot be drawn or encoded; [`Error::Io`] when the file cannot be written.
#[cfg(feature = "plot")]
pub fn plot_png(path: &Path, title: &str, knob: &str, points: &[SweepPoint]) -> Result<()> {
    use plotters::prelude::*;
    let front = pareto_front(points);
    let good: Vec<&SweepPoint> = points
        .iter()
        .filter(|p| {
            p.seconds > 0.0 && p.error > 0.0 && p.seconds.is_finite() && p.error.is_finite()
        })
        .collect();
    if good.is_empty() {
        return Err(Error::Unsupported(format!(
            "{}: no point with positive time and error to plot",
            path.display()
        )));
    }
    let (w, h) = (800u32, 600u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    let font = crate::oracle::font::family();
    let fail = |e: String| Error::format(path, format!("cannot draw the plot: {e}"));
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let span = |v: Vec<f64>| {
            let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = v.iter().cloned().fold(0.0, f64::max);
            (lo / 2.0)..(hi * 2.0)
        };
        let xs = span(good.iter().map(|p| p.seconds).collect());
        let ys = span(good.iter().map(|p| p.error).collect());
        let mut b = ChartBuilder::on(&root);
        b.margin(24)
            .x_label_area_size(56)
            .y_label_area_size(84)
            .caption(title, (font, 24));
        let mut chart = b
            .build_cartesian_2d(xs.log_scale(), ys.log_scale())
            .map_err(|e| fail(e.to_string()))?;
        let fmt = |v: &f64| tick_label(*v);
        chart
            .configure_mesh()
            .x_desc("median time per run (s)")
            .y_desc("error")
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&fmt)
            .y_label_formatter(&fmt)
            .label_style((font, 16))
            .axis_desc_style((font, 18))
            .draw()
            .map_err(|e| fail(e.to_string()))?;
        chart
            .draw_series(
                good.iter()
                    .map(|p| Circle::new((p.seconds, p.error), 5, BLUE.filled())),
            )
            .map_err(|e| fail(e.to_string()))?;
        let mut f: Vec<(f64, f64)> = points
            .iter()
            .zip(&front)
            .filter(|(p, &on)| on && p.seconds > 0.0 && p.error > 0.0)
            .map(|(p, _)| (p.seconds, p.error))
            .collect();
        f.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(f.clone(), RED.stroke_width(2)))
            .map_err(|e| fail(e.to_string()))?;
        chart
            .draw_series(good.iter().map(|p| {
                EmptyElement::at((p.seconds, p.error))
                    + Text::new(
                        format!("{knob} = {}", tick_label(p.value)),
                        (8, -18),
                        (font, 15),
                    )
            }))
            .map_err(|e| fail(e.to_string()))?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    crate::io::write_png_rgb8(path, w as usize, h as usize, buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: the O(n²) definition of the front, applied literally.
    fn brute_front(p: &[SweepPoint]) -> Vec<bool> {
        (0..p.len())
            .map(|i| {
                p[i].seconds.is_finite()
                    && p[i].error.is_finite()
                    && !(0..p.len()).any(|j| {
                        p[j].seconds <= p[i].seconds
                            && p[j].error <= p[i].error
                            && (p[j].seconds < p[i].seconds || p[j].error < p[i].error)
                    })
            })
            .collect()
    }

    #[test]
    fn pareto_front_matches_brute_force_definition() {
        let mut g = crate::num::rng::Lcg(12345);
        let mut next = || ((g.next_u64() >> 33) % 7) as f64;
        for n in [0, 1, 2, 5, 17, 40] {
            for _ in 0..50 {
                let pts: Vec<SweepPoint> = (0..n)
                    .map(|i| SweepPoint {
                        value: i as f64,
                        seconds: next(),
                        error: next(),
                    })
                    .collect();
                assert_eq!(pareto_front(&pts), brute_front(&pts), "{pts:?}");
            }
        }
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(0.1 + 0.2), "0.3");
        assert_eq!(tick_label(25.0), "25");
        assert_eq!(tick_label(0.025), "0.025");
        assert_eq!(tick_label(1e-5), "1e-5");
        assert_eq!(tick_label(2.5e-7), "2.5e-7");
        assert_eq!(tick_label(123456.0), "1.23e5");
        assert_eq!(tick_label(0.0012345), "0.00123");
        assert_eq!(tick_label(-0.3), "-0.3");
    }

    #[test]
    fn csv_and_plot_are_written() {
        let dir = tempfile::tempdir().unwrap();
        let pts = vec![
            SweepPoint {
                value: 1.0,
                seconds: 1e-3,
                error: 1e-2,
            },
            SweepPoint {
                value: 2.0,
                seconds: 2e-3,
                error: 1e-4,
            },
            SweepPoint {
                value: 3.0,
                seconds: 3e-3,
                error: 1e-3,
            },
        ];
        write_csv(&dir.path().join("s.csv"), "n", &pts).unwrap();
        let csv = std::fs::read_to_string(dir.path().join("s.csv")).unwrap();
        assert_eq!(csv.lines().nth(3).unwrap(), "n,3,3e-3,1e-3,0");
        let png = std::env::var("BRUME_KEEP_PLOT")
            .map(std::path::PathBuf::from)
            .unwrap_or(dir.path().join("s.png"));
        plot_png(&png, "test", "n", &pts).unwrap();
        assert!(crate::io::read_field(&png).unwrap().shape == vec![600, 800]);
    }
}
