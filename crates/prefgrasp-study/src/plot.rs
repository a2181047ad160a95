//! SVG plots of a study's results (plotters' SVG backend; no font files:
//! text is written as SVG `<text>`).
//!
//! - `fig4_training.svg`: test accuracy per epoch on the source hand,
//!   baseline and the three SMU metrics, one panel per task (Fig. 4).
//! - `fig5_refining_<task>.svg`: refining on the target hand after each
//!   transfer method for one task (Fig. 5), with the from-scratch control.
//! - `fig6_refining_<method>.svg`: refining after TrEW (or the last
//!   method) across the tasks (Fig. 6).
//! - `fig7_flow.svg`: one command's ranking from the learned model through
//!   transfer and refining (Fig. 7), as text.
//! - `fig7_flow.png`: the same flow with the rendered grasps at each step,
//!   as the paper draws it ([`crate::figure7`]).
//!
//! Curves are means over the seeds; the grey line is the mean ceiling of
//! the test trials.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::error::{Result, StudyError};
use crate::report::{MeanCurve, StudyResults};
use crate::scenario::{hand_title, task_title};

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn perr(name: &str, e: impl std::fmt::Display) -> StudyError {
    StudyError::Plot {
        name: name.to_owned(),
        message: e.to_string(),
    }
}

/// Draws one panel of curves. `x0` is the x value of each curve's first
/// point (1 for training epochs, 0 for "right after transfer").
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    name: &str,
    title: &str,
    x_label: &str,
    curves: &[(&str, &[f64])],
    ceiling: Option<f64>,
    x0: usize,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let len = curves.iter().map(|c| c.1.len()).max().unwrap_or(1).max(2);
    let lo = curves
        .iter()
        .flat_map(|c| c.1.iter().copied())
        .fold(1.0f64, f64::min);
    let y0 = ((lo - 0.05) * 10.0).floor() / 10.0;
    let y0 = y0.clamp(0.0, 0.9);
    let x_end = (x0 + len - 1) as f64;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(x0 as f64..x_end, y0..1.0)
        .map_err(|e| perr(name, e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("test accuracy")
        .x_labels(len.min(12))
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.2}"))
        .draw()
        .map_err(|e| perr(name, e))?;
    if let Some(c) = ceiling {
        chart
            .draw_series(LineSeries::new(
                [(x0 as f64, c), (x_end, c)],
                ShapeStyle::from(&RGBColor(150, 150, 150)).stroke_width(2),
            ))
            .map_err(|e| perr(name, e))?
            .label("ceiling")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(150, 150, 150)));
    }
    for (i, (label, ys)) in curves.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let pts: Vec<(f64, f64)> = ys
            .iter()
            .enumerate()
            .map(|(j, &y)| ((x0 + j) as f64, y))
            .collect();
        chart
            .draw_series(LineSeries::new(
                pts,
                ShapeStyle::from(&color).stroke_width(2),
            ))
            .map_err(|e| perr(name, e))?
            .label(*label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| perr(name, e))?;
    Ok(())
}

fn curves_of<'a>(all: &'a [MeanCurve], task: &str) -> Vec<(&'a str, &'a [f64])> {
    all.iter()
        .filter(|c| c.task == task)
        .map(|c| (c.method.as_str(), c.mean.as_slice()))
        .collect()
}

fn mean_ceiling(r: &StudyResults, task: &str, source: bool) -> Option<f64> {
    let v: Vec<f64> = r
        .runs
        .iter()
        .filter(|x| x.task == task)
        .map(|x| {
            if source {
                x.source_ceiling
            } else {
                x.target_ceiling
            }
        })
        .collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Writes the plots into `dir` and returns their paths.
///
/// # Errors
/// [`StudyError::Plot`] naming the file.
pub fn write_plots(r: &StudyResults, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let n = r.tasks.len().max(1);
    let (src, tgt) = (hand_title(&r.hands.0), hand_title(&r.hands.1));

    // Fig. 4.
    let name = "fig4_training.svg";
    let path = dir.join(name);
    {
        let root = SVGBackend::new(&path, (420 * n as u32, 380)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| perr(name, e))?;
        for (area, task) in root.split_evenly((1, n)).iter().zip(&r.tasks) {
            panel(
                area,
                name,
                &format!("{src}, {}", task_title(task)),
                "epoch",
                &curves_of(&r.training_curves, task),
                mean_ceiling(r, task, true),
                1,
            )?;
        }
        root.present().map_err(|e| perr(name, e))?;
    }
    out.push(path);

    // Fig. 5: every transfer method on the flow task.
    let task5 = if r.tasks.contains(&r.experiment.flow_task) {
        r.experiment.flow_task.clone()
    } else {
        r.tasks.first().cloned().unwrap_or_default()
    };
    let name5 = format!("fig5_refining_{task5}.svg");
    let path = dir.join(&name5);
    {
        let root = SVGBackend::new(&path, (640, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| perr(&name5, e))?;
        panel(
            &root,
            &name5,
            &format!(
                "{tgt}, {}: refining (SMUWT) after each transfer",
                task_title(&task5)
            ),
            "refining epoch (0 = right after transfer)",
            &curves_of(&r.refining_curves, &task5),
            mean_ceiling(r, &task5, false),
            0,
        )?;
        root.present().map_err(|e| perr(&name5, e))?;
    }
    out.push(path);

    // Fig. 6: TrEW (or the last transfer method) per task.
    let methods: Vec<String> = r
        .runs
        .first()
        .map(|x| x.transfer.iter().map(|t| t.method.clone()).collect())
        .unwrap_or_default();
    let fig6 = methods
        .iter()
        .find(|m| *m == "TrEW")
        .or_else(|| methods.last())
        .cloned();
    if let Some(method) = fig6 {
        let name6 = format!("fig6_refining_{}.svg", method.to_lowercase());
        let path = dir.join(&name6);
        {
            let root = SVGBackend::new(&path, (640, 420)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| perr(&name6, e))?;
            let curves: Vec<(String, &[f64])> = r
                .refining_curves
                .iter()
                .filter(|c| c.method == method)
                .map(|c| (task_title(&c.task), c.mean.as_slice()))
                .collect();
            let refs: Vec<(&str, &[f64])> = curves.iter().map(|(a, b)| (a.as_str(), *b)).collect();
            panel(
                &root,
                &name6,
                &format!("{tgt}: refining (SMUWT) after {method}, per task"),
                "refining epoch (0 = right after transfer)",
                &refs,
                None,
                0,
            )?;
            root.present().map_err(|e| perr(&name6, e))?;
        }
        out.push(path);
    }

    // Fig. 7.
    if let Some(flow) = &r.flow {
        let name = "fig7_flow.svg";
        let path = dir.join(name);
        let steps = flow.steps.len().max(1) as i32;
        let (w, h) = (260 * steps + 40, 260);
        {
            let root = SVGBackend::new(&path, (w as u32, h as u32)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| perr(name, e))?;
            let order = |rank: &[u32]| -> String {
                let mut idx: Vec<usize> = (0..rank.len()).collect();
                idx.sort_by_key(|&k| rank[k]);
                idx.iter()
                    .map(|&k| flow.strategies.get(k).cloned().unwrap_or_default())
                    .collect::<Vec<_>>()
                    .join(" > ")
            };
            root.draw(&Text::new(
                format!(
                    "{} command {}: predicted order at each step (seed {})",
                    task_title(&flow.task),
                    flow.command,
                    flow.seed
                ),
                (20, 15),
                ("sans-serif", 18),
            ))
            .map_err(|e| perr(name, e))?;
            for (i, st) in flow.steps.iter().enumerate() {
                let x = 20 + 260 * i as i32;
                let ok = st.predicted == st.majority;
                let color = if ok {
                    RGBColor(44, 160, 44)
                } else {
                    RGBColor(214, 39, 40)
                };
                root.draw(&Rectangle::new(
                    [(x, 50), (x + 230, 230)],
                    ShapeStyle::from(&color).stroke_width(2),
                ))
                .map_err(|e| perr(name, e))?;
                let lines = [
                    st.label.clone(),
                    format!("on the {}", hand_title(&st.hand)),
                    "predicted:".to_owned(),
                    order(&st.predicted),
                    "majority of evaluators:".to_owned(),
                    order(&st.majority),
                    if ok {
                        "exact order: right".into()
                    } else {
                        "exact order: wrong".into()
                    },
                ];
                for (j, l) in lines.iter().enumerate() {
                    root.draw(&Text::new(
                        l.clone(),
                        (x + 8, 62 + 23 * j as i32),
                        ("sans-serif", 13),
                    ))
                    .map_err(|e| perr(name, e))?;
                }
                if i + 1 < flow.steps.len() {
                    root.draw(&PathElement::new(
                        vec![(x + 232, 140), (x + 258, 140)],
                        ShapeStyle::from(&BLACK).stroke_width(2),
                    ))
                    .map_err(|e| perr(name, e))?;
                }
            }
            root.present().map_err(|e| perr(name, e))?;
        }
        out.push(path);
        if let Some(png) = crate::figure7::write_fig7_png(flow, r.simulation.as_ref(), dir)? {
            out.push(png);
        }
    }
    Ok(out)
}

/// Writes the adaptation curves of [`crate::adaptation::adaptation_curve`]
/// to `path` (SVG): held-out exact-order accuracy against the number of
/// the evaluator's rankings, one line per method, with bars of ± the
/// standard deviation of the per-seed means.
///
/// # Errors
/// [`StudyError::Plot`] naming the file.
pub fn write_adaptation_plot(
    curve: &crate::adaptation::AdaptationCurve,
    path: &Path,
) -> Result<()> {
    let name = path.file_name().map_or_else(
        || "adaptation.svg".to_owned(),
        |n| n.to_string_lossy().into_owned(),
    );
    let x_end = curve
        .settings
        .budgets
        .iter()
        .copied()
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    let lo = curve
        .points
        .iter()
        .map(|p| p.accuracy - p.seed_std)
        .fold(1.0f64, f64::min);
    let hi = curve
        .points
        .iter()
        .map(|p| p.accuracy + p.seed_std)
        .fold(0.0f64, f64::max);
    let y0 = (((lo - 0.05) * 10.0).floor() / 10.0).clamp(0.0, 0.9);
    let y1 = (((hi + 0.05) * 10.0).ceil() / 10.0).clamp(y0 + 0.1, 1.0);
    let root = SVGBackend::new(path, (720, 460)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(&name, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Per-operator adaptation, 3-finger hand, SIMULATED evaluators ({} x {} seeds, spread x{})",
                curve.settings.evaluators,
                curve.settings.seeds.len(),
                curve.settings.spread_scale
            ),
            ("sans-serif", 16),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(-0.5..x_end + 0.5, y0..y1)
        .map_err(|e| perr(&name, e))?;
    chart
        .configure_mesh()
        .x_desc("the evaluator's rankings used")
        .y_desc("held-out exact-order accuracy")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.2}"))
        .draw()
        .map_err(|e| perr(&name, e))?;
    for (i, method) in curve.methods().iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let pts: Vec<(f64, f64, f64)> = curve
            .points
            .iter()
            .filter(|p| &p.method == method)
            .map(|p| (p.rankings as f64, p.accuracy, p.seed_std))
            .collect();
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|&(x, y, _)| (x, y)),
                ShapeStyle::from(&color).stroke_width(2),
            ))
            .map_err(|e| perr(&name, e))?
            .label(method.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        let dx = 0.08 * (i as f64 - 2.0);
        chart
            .draw_series(
                pts.iter().map(|&(x, y, s)| {
                    PathElement::new(vec![(x + dx, y - s), (x + dx, y + s)], color)
                }),
            )
            .map_err(|e| perr(&name, e))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| perr(&name, e))?;
    root.present().map_err(|e| perr(&name, e))?;
    Ok(())
}

/// The sweep's heat map: one row per family, one column per claim, each
/// cell coloured by its verdict (green holds, red does not hold, grey not
/// shown) with the difference the verdict was decided on (mean ± std over
/// seeds).
///
/// # Errors
/// [`StudyError::Plot`] if the SVG cannot be written.
pub fn write_sweep_heatmap(r: &crate::sweep::SweepResults, path: &Path) -> Result<()> {
    use crate::sweep::Verdict;
    let name = path.display().to_string();
    let (label_w, col_w, head_h, row_h) = (210i32, 150i32, 120i32, 44i32);
    let cols = r.claims.len() as i32;
    let rows = r.families.len() as i32;
    let legend_h = 40;
    let size = (
        (label_w + cols * col_w + 10) as u32,
        (head_h + rows * row_h + legend_h + 10) as u32,
    );
    let root = SVGBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(&name, e))?;
    let title = format!(
        "Where the paper's claims hold — SIMULATED study, {} seed(s){}",
        r.config.experiment.seeds.len(),
        if r.config.quick { ", quick" } else { "" }
    );
    root.draw(&Text::new(title, (10, 8), ("sans-serif", 17).into_font()))
        .map_err(|e| perr(&name, e))?;
    let colour = |v: Verdict| match v {
        Verdict::Holds => RGBColor(120, 200, 120),
        Verdict::DoesNotHold => RGBColor(230, 120, 110),
        Verdict::NotShown => RGBColor(210, 210, 210),
    };
    for (j, (id, _)) in r.claims.iter().enumerate() {
        let x = label_w + j as i32 * col_w + 4;
        // Claim ids split at underscores over up to three lines.
        let words: Vec<&str> = id.split('_').collect();
        let per_line = words.len().div_ceil(3).max(1);
        for (l, chunk) in words.chunks(per_line).enumerate() {
            root.draw(&Text::new(
                chunk.join("_"),
                (x, 40 + l as i32 * 18),
                ("sans-serif", 14).into_font(),
            ))
            .map_err(|e| perr(&name, e))?;
        }
    }
    for (i, f) in r.families.iter().enumerate() {
        let y = head_h + i as i32 * row_h;
        root.draw(&Text::new(
            f.family.name.clone(),
            (8, y + row_h / 2 - 8),
            ("sans-serif", 14).into_font(),
        ))
        .map_err(|e| perr(&name, e))?;
        for (j, (id, _)) in r.claims.iter().enumerate() {
            let x = label_w + j as i32 * col_w;
            let Some(c) = r.cell(&f.family.name, id) else {
                continue;
            };
            root.draw(&Rectangle::new(
                [(x + 1, y + 1), (x + col_w - 1, y + row_h - 1)],
                colour(c.verdict).filled(),
            ))
            .map_err(|e| perr(&name, e))?;
            root.draw(&Text::new(
                c.verdict.name().replace('_', " "),
                (x + 6, y + 5),
                ("sans-serif", 13).into_font(),
            ))
            .map_err(|e| perr(&name, e))?;
            if let Some(q) = c.numbers.iter().find(|q| q.name.contains(" - ")) {
                root.draw(&Text::new(
                    format!("d {:+.3} ± {:.3}", q.stat.mean, q.stat.std),
                    (x + 6, y + 24),
                    ("sans-serif", 12).into_font(),
                ))
                .map_err(|e| perr(&name, e))?;
            }
        }
    }
    let y = head_h + rows * row_h + 12;
    root.draw(&Text::new(
        "d: the per-seed difference the verdict is decided on (see sweep.md); green holds, red does not hold, grey not shown",
        (8, y),
        ("sans-serif", 12).into_font(),
    ))
    .map_err(|e| perr(&name, e))?;
    root.present().map_err(|e| perr(&name, e))?;
    Ok(())
}
