//! A grid of small line charts sharing the frames axis: the learner diagnostics of one run.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{colour, font, frames_text, DrawResult, Figure};

/// One line of a panel.
pub(crate) struct Series {
    pub label: String,
    /// `(frames, value)`, sorted by frames.
    pub points: Vec<(f64, f64)>,
    /// Drawn dashed and thin (a reference such as a marginal).
    pub reference: bool,
    /// Palette index (a reference shares its term's colour).
    pub colour: usize,
}

/// One chart of the grid.
pub(crate) struct Panel {
    pub title: String,
    pub series: Vec<Series>,
    /// Logarithmic y axis (values ≤ 0 are dropped).
    pub log_y: bool,
}

/// Panels in a grid of `columns`.
pub(crate) struct PanelsFigure {
    pub title: String,
    pub panels: Vec<Panel>,
    pub columns: usize,
}

impl Figure for PanelsFigure {
    fn size(&self) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(self.columns.max(1)) as u32;
        (560 * self.columns as u32, 60 + 380 * rows)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(&self.title, font(22))?;
        let columns = self.columns.max(1);
        let rows = self.panels.len().div_ceil(columns);
        for (panel, area) in self.panels.iter().zip(root.split_evenly((rows, columns))) {
            draw_panel(panel, &area)?;
        }
        Ok(())
    }
}

fn draw_panel<DB: DrawingBackend>(panel: &Panel, area: &DrawingArea<DB, Shift>) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let keep = |y: f64| y.is_finite() && (!panel.log_y || y > 0.0);
    let points = || {
        panel
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| keep(p.1))
    };
    let x_max = points().map(|p| p.0).fold(1.0, f64::max);
    let (lo, hi) = points().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        (lo.min(p.1), hi.max(p.1))
    });
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.1, 1.0) };
    let x_fmt = |x: &f64| frames_text(*x);
    // The two branches differ in the y coordinate type only.
    if panel.log_y {
        let (lo, hi) = (lo * 0.8, hi * 1.25);
        let mut chart = builder(area, &panel.title)
            .build_cartesian_2d(0.0..x_max, (lo..hi.max(lo * 10.0)).log_scale())?;
        chart
            .configure_mesh()
            .x_label_formatter(&x_fmt)
            .label_style(font(12))
            .draw()?;
        draw_series(&mut chart, panel, keep)?;
    } else {
        let pad = ((hi - lo) * 0.08).max(1e-6);
        let mut chart =
            builder(area, &panel.title).build_cartesian_2d(0.0..x_max, (lo - pad)..(hi + pad))?;
        chart
            .configure_mesh()
            .x_label_formatter(&x_fmt)
            .label_style(font(12))
            .draw()?;
        draw_series(&mut chart, panel, keep)?;
    }
    Ok(())
}

fn builder<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &'b str,
) -> ChartBuilder<'a, 'b, DB> {
    let mut b = ChartBuilder::on(area);
    b.caption(title, font(16))
        .margin(10)
        .x_label_area_size(32)
        .y_label_area_size(56);
    b
}

/// The panel's lines (references dashed) and its legend.
fn draw_series<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    panel: &Panel,
    keep: impl Fn(f64) -> bool,
) -> DrawResult
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    for s in &panel.series {
        let c = colour(s.colour);
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|p| keep(p.1)).collect();
        if s.reference {
            chart
                .draw_series(DashedLineSeries::new(pts, 6, 4, c.stroke_width(1)))?
                .label(&s.label)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c.stroke_width(1)));
        } else {
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))?
                .label(&s.label)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c.stroke_width(2)));
        }
    }
    legend(chart)
}

fn legend<'a, DB, X, Y>(chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>) -> DrawResult
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .label_font(font(12))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}
