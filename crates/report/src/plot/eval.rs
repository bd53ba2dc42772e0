//! Evaluation figures: box plots of per-run mean returns (Figure 5-5) and an episode's
//! trajectory over the top-down map (Appendix B-3).

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{colour, font, Categories, DrawResult, Figure};
use crate::analysis::{MazeMap, TaskBoxes};

/// One panel per test, one box per agent.
pub(crate) struct BoxesFigure<'a> {
    pub tasks: &'a [TaskBoxes],
}

impl Figure for BoxesFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let widest = self.tasks.iter().map(|t| t.agents.len()).max().unwrap_or(1) as u32;
        ((140 + 110 * widest) * self.tasks.len() as u32, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(
            "Evaluation: mean return per run (box 25–75 %, whiskers 1.5 IQR, × mean)",
            font(20),
        )?;
        let y_max = self
            .tasks
            .iter()
            .flat_map(|t| {
                t.agents
                    .iter()
                    .flat_map(|a| a.stats.outliers.iter().chain([&a.stats.whisker_hi]))
            })
            .copied()
            .fold(1.0, f64::max)
            * 1.1;
        for (panel, task) in root
            .split_evenly((1, self.tasks.len()))
            .iter()
            .zip(self.tasks)
        {
            let n = task.agents.len();
            // Long agent labels would run into their neighbours: cut to the width of a box's
            // slot (the plot area is the panel less the y labels and margins), at ≈ 7 px per
            // character of this font (plotters' own estimate comes out too small here) and
            // two characters of gap.
            let slot = (f64::from(panel.dim_in_pixel().0) - 48.0 - 24.0) / n.max(1) as f64;
            let fits = |t: &str| (t.chars().count() + 2) as f64 * 7.0 <= slot;
            let label_of = |x: &f64| {
                let a = task.agents.get(x.round().max(0.0) as usize);
                a.map(|a| shorten(&format!("{} ({})", a.agent, a.stats.n), fits))
                    .unwrap_or_default()
            };
            let mut chart = ChartBuilder::on(panel)
                .caption(&task.task, font(18))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(48)
                .build_cartesian_2d(Categories::new(n), 0.0..y_max)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .y_desc("mean return per run")
                .x_label_formatter(&label_of)
                .label_style(font(14))
                .axis_desc_style(font(15))
                .max_light_lines(0)
                .bold_line_style(RGBColor(225, 225, 225))
                .draw()?;
            for (i, agent) in task.agents.iter().enumerate() {
                let (x, c, s) = (i as f64, colour(agent.colour), &agent.stats);
                let line = |a: (f64, f64), b: (f64, f64), w: u32| {
                    PathElement::new(vec![a, b], BLACK.stroke_width(w))
                };
                chart.draw_series([
                    Rectangle::new([(x - 0.3, s.q1), (x + 0.3, s.q3)], c.mix(0.45).filled()),
                    Rectangle::new([(x - 0.3, s.q1), (x + 0.3, s.q3)], BLACK.stroke_width(1)),
                ])?;
                chart.draw_series([
                    line((x - 0.3, s.median), (x + 0.3, s.median), 3),
                    line((x, s.whisker_lo), (x, s.q1), 1),
                    line((x, s.q3), (x, s.whisker_hi), 1),
                    line((x - 0.12, s.whisker_lo), (x + 0.12, s.whisker_lo), 1),
                    line((x - 0.12, s.whisker_hi), (x + 0.12, s.whisker_hi), 1),
                ])?;
                chart.draw_series(
                    s.outliers
                        .iter()
                        .map(|&v| Circle::new((x, v), 4, BLACK.stroke_width(1))),
                )?;
                chart.draw_series(std::iter::once(Cross::new(
                    (x, s.mean),
                    5,
                    BLACK.stroke_width(2),
                )))?;
            }
        }
        Ok(())
    }
}

/// One episode's path over the first level's map.
pub(crate) struct TrajectoryFigure<'a> {
    pub title: String,
    pub map: &'a MazeMap,
    /// World positions on the first level, one per agent step.
    pub path: Vec<(f64, f64)>,
    /// First-level targets: `(x, y, found)`.
    pub targets: Vec<(f64, f64, bool)>,
}

/// Viridis, stopped short of its palest yellow so late steps stay visible on the floor.
fn time_colour(t: f64) -> RGBColor {
    ViridisRGB::get_color(0.92 * t.clamp(0.0, 1.0))
}

impl TrajectoryFigure<'_> {
    /// Pixels per maze cell.
    fn cell(&self) -> u32 {
        (640 / self.map.width().max(self.map.height()) as u32).clamp(12, 64)
    }
}

/// Heights and widths around the map, in pixels.
const TOP: u32 = 56;
const BAR: u32 = 110;
const MARGIN: u32 = 10;
const X_AXIS: u32 = 40;
const Y_AXIS: u32 = 60;

impl Figure for TrajectoryFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let cell = self.cell();
        let (w, h) = (
            cell * self.map.width() as u32,
            cell * self.map.height() as u32,
        );
        (w + 2 * MARGIN + Y_AXIS + BAR, TOP + h + 2 * MARGIN + X_AXIS)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let (width, _) = root.dim_in_pixel();
        let (top, body) = root.split_vertically(TOP);
        let (left, right) = body.split_horizontally(width - BAR);
        let found = self.targets.iter().filter(|t| t.2).count();
        let legend = format!(
            "▲ start   ■ end   ● found ({found})   ○ missed ({})",
            self.targets.len() - found
        );
        let centre = |size| font(size).pos(Pos::new(HPos::Center, VPos::Top));
        top.draw_text(&self.title, &centre(18), (width as i32 / 2, 6))?;
        top.draw_text(&legend, &centre(14), (width as i32 / 2, 32))?;
        let (cols, rows) = (self.map.width() as f64, self.map.height() as f64);
        // The plot area is exactly the map's pixel size, so cells stay square.
        let mut chart = ChartBuilder::on(&left)
            .margin(MARGIN)
            .x_label_area_size(X_AXIS)
            .y_label_area_size(Y_AXIS)
            .build_cartesian_2d(0.0..100.0 * cols, 0.0..100.0 * rows)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (world units)")
            .y_desc("y (world units)")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(font(12))
            .axis_desc_style(font(13))
            .draw()?;
        let (wall, floor) = (RGBColor(70, 70, 80), RGBColor(242, 240, 234));
        chart.draw_series(self.map.cells().map(|(row, col, is_wall)| {
            // Cell (row, col) spans x ∈ [100·col, 100·col + 100], y ∈ [100·(H−1−row), 100·(H−row)] (ENV_SPEC §3).
            let (x0, y0) = (100.0 * col as f64, 100.0 * (rows - 1.0 - row as f64));
            Rectangle::new(
                [(x0, y0), (x0 + 100.0, y0 + 100.0)],
                if is_wall { wall } else { floor }.filled(),
            )
        }))?;
        let steps = self.path.len().saturating_sub(1).max(1) as f64;
        chart.draw_series(self.path.windows(2).enumerate().map(|(i, w)| {
            PathElement::new(
                vec![w[0], w[1]],
                time_colour(i as f64 / steps).stroke_width(3),
            )
        }))?;
        let red = RGBColor(214, 39, 40);
        chart.draw_series(self.targets.iter().map(|&(x, y, found)| {
            let style = if found {
                red.filled()
            } else {
                red.stroke_width(2)
            };
            Circle::new((x, y), 7, style)
        }))?;
        if let (Some(&start), Some(&end)) = (self.path.first(), self.path.last()) {
            chart.draw_series([
                EmptyElement::at(end) + Rectangle::new([(-5, -5), (5, 5)], BLACK.filled())
            ])?;
            chart.draw_series([TriangleMarker::new(start, 10, BLACK.filled())])?;
        }
        // Colour bar: agent step on the y axis.
        let mut bar = ChartBuilder::on(&right)
            .margin_top(MARGIN)
            .margin_bottom(MARGIN + X_AXIS)
            .margin_left(6)
            .margin_right(30)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..1.0, 0.0..steps)?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc("agent step")
            // The trailing space keeps the label clear of the bar.
            .y_label_formatter(&|v| format!("{v:.0} "))
            .label_style(font(12))
            .axis_desc_style(font(13))
            .draw()?;
        let bands = 64;
        bar.draw_series((0..bands).map(|k| {
            let (lo, hi) = (k as f64 / bands as f64, (k + 1) as f64 / bands as f64);
            Rectangle::new(
                [(0.0, lo * steps), (1.0, hi * steps)],
                time_colour(lo).filled(),
            )
        }))?;
        Ok(())
    }
}

/// `text`, or its longest start that `fits` with "…" marking the cut.
fn shorten(text: &str, fits: impl Fn(&str) -> bool) -> String {
    if fits(text) {
        return text.to_string();
    }
    let chars: Vec<char> = text.chars().collect();
    (0..chars.len())
        .rev()
        .map(|n| format!("{}…", chars[..n].iter().collect::<String>()))
        .find(|cut| fits(cut))
        .unwrap_or_else(|| "…".into())
}

#[cfg(test)]
mod tests {
    #[test]
    fn long_labels_are_cut_and_marked() {
        let at_most = |n: usize| move |t: &str| t.chars().count() <= n;
        assert_eq!(super::shorten("random (5)", at_most(10)), "random (5)");
        assert_eq!(
            super::shorten("IMPALA-LM stage 1 (5)", at_most(8)),
            "IMPALA-…"
        );
        assert_eq!(super::shorten("ab", at_most(0)), "…");
    }
}
