//! Drawing shared by every figure: the bundled font, the palette, number formats, and
//! [`save`], which draws one figure twice, to a PNG and to an SVG.

mod curves;
mod eval;
mod panels;

pub(crate) use curves::{CurvesFigure, SeedsFigure, ThresholdFigure};
pub(crate) use eval::{BoxesFigure, TrajectoryFigure};
pub(crate) use panels::{Panel, PanelsFigure, Series};

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::ranged1d::{KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::ReportError;

/// What a figure's drawing code returns; any backend error converts into it with `?`.
pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// A figure that can draw itself on any plotters backend.
pub(crate) trait Figure {
    /// Size in pixels (the SVG uses the same units).
    fn size(&self) -> (u32, u32);
    /// Draws onto `root`, which is already filled white.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// DejaVu Sans (Bitstream Vera licence, `assets/DejaVuSans-LICENSE.txt`), so text renders
/// without system fonts.
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// The family every text style names.
pub(crate) const SANS: &str = "sans-serif";

fn register_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(SANS, FontStyle::Normal, FONT)
                .map_err(|_| "the bundled DejaVu Sans font did not load".to_string())
        })
        .clone()
}

/// Draws `figure` to `<stem>.png` and `<stem>.svg`; returns both paths.
pub(crate) fn save(figure: &impl Figure, stem: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let plot_error = |path: &Path, message: String| ReportError::Plot {
        path: path.into(),
        message,
    };
    register_font().map_err(|m| plot_error(&png, m))?;
    {
        let root = BitMapBackend::new(&png, figure.size()).into_drawing_area();
        paint(figure, &root).map_err(|e| plot_error(&png, e.to_string()))?;
    }
    {
        let root = SVGBackend::new(&svg, figure.size()).into_drawing_area();
        paint(figure, &root).map_err(|e| plot_error(&svg, e.to_string()))?;
    }
    Ok(vec![png, svg])
}

fn paint<DB: DrawingBackend>(figure: &impl Figure, root: &DrawingArea<DB, Shift>) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    figure.draw(root)?;
    root.present()?;
    Ok(())
}

/// Matplotlib's "tab10": distinct, colour-blind-friendly-ish line colours, by label index.
pub(crate) fn colour(index: usize) -> RGBColor {
    const TAB10: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = TAB10[index % TAB10.len()];
    RGBColor(r, g, b)
}

/// A categorical axis: values are f64 positions (boxes and bars sit at 0, 1, …, n − 1 and
/// may extend between them), ticks only at the integers.
pub(crate) struct Categories {
    n: usize,
    inner: RangedCoordf64,
}

impl Categories {
    /// `n` categories on `[−0.6, n − 0.4]`.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            inner: (-0.6..n as f64 - 0.4).into(),
        }
    }
}

impl Ranged for Categories {
    type ValueType = f64;
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            return Vec::new();
        }
        (0..self.n).map(|i| i as f64).collect()
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

/// Frames as axis text, three significant digits: `0`, `500k`, `2.5M`, `12.3M`, `1.2G`.
pub(crate) fn frames_text(x: f64) -> String {
    let (value, unit) = match x.abs() {
        a if a >= 1e9 => (x / 1e9, "G"),
        a if a >= 1e6 => (x / 1e6, "M"),
        a if a >= 1e3 => (x / 1e3, "k"),
        _ => (x, ""),
    };
    let decimals = match value.abs() {
        a if a >= 99.95 => 0,
        a if a >= 9.995 => 1,
        _ => 2,
    };
    let text = format!("{value:.decimals$}");
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.')
    } else {
        &text
    };
    format!("{text}{unit}")
}

/// Text style of the given size in the bundled font.
pub(crate) fn font(size: u32) -> TextStyle<'static> {
    (SANS, size).into_font().into()
}

#[cfg(test)]
mod tests {
    #[test]
    fn frames_text_units() {
        assert_eq!(super::frames_text(0.0), "0");
        assert_eq!(super::frames_text(500_000.0), "500k");
        assert_eq!(super::frames_text(2_500_000.0), "2.5M");
        assert_eq!(super::frames_text(12_340_000.0), "12.3M");
        assert_eq!(super::frames_text(199_950.0), "200k");
        assert_eq!(super::frames_text(100.0), "100");
        assert_eq!(super::frames_text(7_083_000.0), "7.08M");
        assert_eq!(super::frames_text(3e9), "3G");
    }
}
