//! Learning-curve figures (Figures 5-2, 5-3, 5-4, Appendix B-1/B-2) and the bar chart of
//! frames to a return threshold.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{colour, font, frames_text, Categories, DrawResult, Figure};
use crate::analysis::{LabelCurve, ThresholdRow};

/// Contiguous runs of defined points, so gaps stay gaps.
fn segments<T: Copy>(x: &[f64], values: &[Option<T>]) -> Vec<Vec<(f64, T)>> {
    let mut out: Vec<Vec<(f64, T)>> = Vec::new();
    let mut open = false;
    for (&x, v) in x.iter().zip(values) {
        match (v, open) {
            (Some(v), true) => out.last_mut().expect("open segment").push((x, *v)),
            (Some(v), false) => out.push(vec![(x, *v)]),
            (None, _) => {}
        }
        open = v.is_some();
    }
    out
}

/// Mean curve per label with its band; optional threshold line and stage boundaries.
pub(crate) struct CurvesFigure<'a> {
    pub title: String,
    pub y_desc: String,
    pub curves: &'a [LabelCurve],
    pub threshold: Option<f64>,
    /// `(frames, text)` of dashed vertical lines (curriculum stage starts).
    pub boundaries: Vec<(f64, String)>,
}

impl Figure for CurvesFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 620)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let x_max = self
            .curves
            .iter()
            .flat_map(|c| c.x.last())
            .copied()
            .fold(1.0, f64::max);
        let y_max = self
            .curves
            .iter()
            .flat_map(|c| c.mean.iter().flatten().map(|p| p.hi));
        let y_max = y_max.chain(self.threshold).fold(1.0, f64::max) * 1.08;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, font(22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)?;
        chart
            .configure_mesh()
            .x_desc("frames")
            .y_desc(&self.y_desc)
            .x_label_formatter(&|x| frames_text(*x))
            .label_style(font(15))
            .axis_desc_style(font(17))
            .max_light_lines(0)
            .bold_line_style(RGBColor(225, 225, 225))
            .draw()?;
        for (x, text) in &self.boundaries {
            let line = vec![(*x, 0.0), (*x, y_max)];
            chart.draw_series(DashedLineSeries::new(
                line,
                6,
                5,
                BLACK.mix(0.6).stroke_width(1),
            ))?;
            chart.draw_series(std::iter::once(Text::new(
                text.clone(),
                (*x, y_max * 0.97),
                font(15),
            )))?;
        }
        if let Some(t) = self.threshold {
            let line = vec![(0.0, t), (x_max, t)];
            chart
                .draw_series(DashedLineSeries::new(
                    line,
                    4,
                    4,
                    BLACK.mix(0.5).stroke_width(1),
                ))?
                .label(format!("return {t}"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
        }
        for curve in self.curves {
            let c = colour(curve.colour);
            for segment in segments(&curve.x, &curve.mean) {
                let mut outline: Vec<(f64, f64)> =
                    segment.iter().map(|(x, p)| (*x, p.hi)).collect();
                outline.extend(segment.iter().rev().map(|(x, p)| (*x, p.lo)));
                chart.draw_series(std::iter::once(Polygon::new(outline, c.mix(0.18).filled())))?;
            }
            let name = format!("{} ({} seeds)", curve.label, curve.seeds.len());
            for (i, segment) in segments(&curve.x, &curve.mean).into_iter().enumerate() {
                let line = LineSeries::new(
                    segment.into_iter().map(|(x, p)| (x, p.mean)),
                    c.stroke_width(2),
                );
                let drawn = chart.draw_series(line)?;
                if i == 0 {
                    drawn.label(name.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font(font(15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .draw()?;
        Ok(())
    }
}

/// One panel per seed, every label's smoothed curve of that seed in it (Appendix B).
pub(crate) struct SeedsFigure<'a> {
    pub title: String,
    pub curves: &'a [LabelCurve],
}

impl SeedsFigure<'_> {
    fn seeds(&self) -> Vec<u64> {
        let mut seeds: Vec<u64> = self
            .curves
            .iter()
            .flat_map(|c| c.seeds.iter().map(|s| s.0))
            .collect();
        seeds.sort_unstable();
        seeds.dedup();
        seeds
    }

    fn grid(&self) -> (usize, usize) {
        let n = self.seeds().len().max(1);
        let cols = if n == 1 { 1 } else { 2 };
        (n.div_ceil(cols), cols)
    }
}

impl Figure for SeedsFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let (rows, cols) = self.grid();
        (560 * cols as u32, 50 + 380 * rows as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(&self.title, font(22))?;
        let x_max = self
            .curves
            .iter()
            .flat_map(|c| c.x.last())
            .copied()
            .fold(1.0, f64::max);
        let y_max = self
            .curves
            .iter()
            .flat_map(|c| c.seeds.iter().flat_map(|s| s.1.iter().flatten()))
            .copied()
            .fold(1.0, f64::max)
            * 1.08;
        for (panel, seed) in root.split_evenly(self.grid()).iter().zip(self.seeds()) {
            let mut chart = ChartBuilder::on(panel)
                .caption(format!("seed {seed}"), font(17))
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(44)
                .build_cartesian_2d(0.0..x_max, 0.0..y_max)?;
            chart
                .configure_mesh()
                .x_desc("frames")
                .y_desc("return")
                .x_label_formatter(&|x| frames_text(*x))
                .label_style(font(13))
                .axis_desc_style(font(14))
                .max_light_lines(0)
                .bold_line_style(RGBColor(225, 225, 225))
                .draw()?;
            for curve in self.curves {
                let c = colour(curve.colour);
                let Some((_, values)) = curve.seeds.iter().find(|s| s.0 == seed) else {
                    continue;
                };
                for (i, segment) in segments(&curve.x, values).into_iter().enumerate() {
                    let drawn = chart.draw_series(LineSeries::new(segment, c.stroke_width(2)))?;
                    if i == 0 {
                        drawn.label(curve.label.clone()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2))
                        });
                    }
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .label_font(font(12))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .draw()?;
        }
        Ok(())
    }
}

/// Horizontal bars: frames each label's mean curve needs to reach the threshold.
pub(crate) struct ThresholdFigure<'a> {
    pub threshold: f64,
    pub reference: String,
    pub rows: &'a [ThresholdRow],
}

impl Figure for ThresholdFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 120 + 70 * self.rows.len() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let n = self.rows.len();
        let reached = self.rows.iter().flat_map(|r| {
            r.frames
                .into_iter()
                .chain(r.seeds.iter().flatten().copied())
        });
        let x_max = reached.fold(1.0, f64::max) * 1.45;
        // Row i sits at y = n − 1 − i so the first label is on top.
        let y_of = |i: usize| (n - 1 - i) as f64;
        let label_width = self
            .rows
            .iter()
            .map(|r| r.label.chars().count() as u32 * 9)
            .max()
            .unwrap_or(60);
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!(
                    "Frames until the mean return reaches {} (dots: single seeds)",
                    self.threshold
                ),
                font(20),
            )
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(label_width + 20)
            .build_cartesian_2d(0.0..x_max, Categories::new(n))?;
        let label_of = |y: &f64| {
            let i = n as f64 - 1.0 - y.round();
            self.rows
                .get(i as usize)
                .map(|r| r.label.clone())
                .unwrap_or_default()
        };
        chart
            .configure_mesh()
            .disable_y_mesh()
            .x_desc("frames")
            .x_label_formatter(&|x| frames_text(*x))
            .y_label_formatter(&label_of)
            .label_style(font(15))
            .axis_desc_style(font(16))
            .max_light_lines(0)
            .bold_line_style(RGBColor(225, 225, 225))
            .draw()?;
        for (i, row) in self.rows.iter().enumerate() {
            let (y, c) = (y_of(i), colour(row.colour));
            let text = match (row.frames, row.saving) {
                (Some(f), Some(s)) if row.label != self.reference => {
                    let (amount, word) = if s >= 0.0 { (s, "fewer") } else { (-s, "more") };
                    format!(
                        "{}  ({:.1} % {word} than {})",
                        frames_text(f),
                        100.0 * amount,
                        self.reference
                    )
                }
                (Some(f), _) => frames_text(f),
                (None, _) => "not reached".to_string(),
            };
            let end = row.frames.unwrap_or(0.0);
            if end > 0.0 {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(0.0, y - 0.3), (end, y + 0.3)],
                    c.filled(),
                )))?;
            }
            let right = row.seeds.iter().flatten().copied().fold(end, f64::max);
            chart.draw_series(std::iter::once(Text::new(
                text,
                (right + x_max * 0.015, y + 0.12),
                font(15),
            )))?;
            let dots = row
                .seeds
                .iter()
                .flatten()
                .map(|&f| Circle::new((f, y), 4, BLACK.filled()));
            chart.draw_series(dots)?;
        }
        Ok(())
    }
}
