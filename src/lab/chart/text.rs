//! Text for the charts: tiny-skia draws no text, so each glyph's outline (ab_glyph, from egui's
//! bundled Ubuntu Light, Hack where Ubuntu has no glyph) becomes a tiny-skia path.
//! Also the two ways the charts write text on their parts: a legend entry's lines and an x
//! tick's grid line with its label.

use super::draw::{line, paint, stroke, Canvas};
use super::{ChartError, Plot, INK};
use ab_glyph::{Font, FontRef, GlyphId, OutlineCurve};
use tiny_skia::{Paint, Path, PathBuilder};

/// Where a line of text sits relative to its anchor point (always on the baseline).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Align {
    Left,
    Centre,
    Right,
}

pub struct Fonts {
    faces: [FontRef<'static>; 2],
}

impl Fonts {
    pub fn load() -> Result<Self, ChartError> {
        let face = |bytes: &'static [u8], name: &str| {
            FontRef::try_from_slice(bytes).map_err(|e| ChartError::Font(format!("{name}: {e}")))
        };
        Ok(Fonts {
            faces: [
                face(epaint_default_fonts::UBUNTU_LIGHT, "Ubuntu Light")?,
                face(epaint_default_fonts::HACK_REGULAR, "Hack")?,
            ],
        })
    }

    /// The first face that has a glyph for `c` (the first face's `.notdef` when none has).
    fn glyph(&self, c: char) -> (&FontRef<'static>, GlyphId) {
        for face in &self.faces {
            let id = face.glyph_id(c);
            if id.0 != 0 {
                return (face, id);
            }
        }
        (&self.faces[0], self.faces[0].glyph_id(c))
    }

    /// `text` at `size` pixels (ab_glyph's scale: ascent to descent) as one path, its baseline
    /// from (0, 0) rightwards, y down; and its advance width. `None` for blank text.
    pub fn path(&self, text: &str, size: f32) -> (Option<Path>, f32) {
        let mut pb = PathBuilder::new();
        let mut pen = 0.0f32;
        let mut previous: Option<(usize, GlyphId)> = None;
        for c in text.chars() {
            let (face, id) = self.glyph(c);
            let scale = size / face.height_unscaled();
            let face_index = usize::from(!std::ptr::eq(face, &self.faces[0]));
            if let Some((f, p)) = previous {
                if f == face_index {
                    pen += face.kern_unscaled(p, id) * scale;
                }
            }
            if let Some(outline) = face.outline(id) {
                let at = |p: ab_glyph::Point| (pen + p.x * scale, -p.y * scale);
                let mut last: Option<ab_glyph::Point> = None;
                for curve in &outline.curves {
                    let start = match curve {
                        OutlineCurve::Line(a, _)
                        | OutlineCurve::Quad(a, _, _)
                        | OutlineCurve::Cubic(a, _, _, _) => *a,
                    };
                    // A curve that does not continue the last one starts a new contour.
                    if last != Some(start) {
                        if last.is_some() {
                            pb.close();
                        }
                        let (x, y) = at(start);
                        pb.move_to(x, y);
                    }
                    last = Some(match curve {
                        OutlineCurve::Line(_, b) => {
                            let (x, y) = at(*b);
                            pb.line_to(x, y);
                            *b
                        }
                        OutlineCurve::Quad(_, c1, b) => {
                            let ((cx, cy), (x, y)) = (at(*c1), at(*b));
                            pb.quad_to(cx, cy, x, y);
                            *b
                        }
                        OutlineCurve::Cubic(_, c1, c2, b) => {
                            let ((ax, ay), (bx, by), (x, y)) = (at(*c1), at(*c2), at(*b));
                            pb.cubic_to(ax, ay, bx, by, x, y);
                            *b
                        }
                    });
                }
                if last.is_some() {
                    pb.close();
                }
            }
            pen += face.h_advance_unscaled(id) * scale;
            previous = Some((face_index, id));
        }
        (pb.finish(), pen)
    }

    /// The box of `text` at `size` drawn with its baseline's left end at (0, 0): its advance
    /// width, and how far the first face's ascent and descent reach above and below the
    /// baseline (both positive). What a chart's label layout keeps apart.
    pub fn extent(&self, text: &str, size: f32) -> (f32, f32, f32) {
        let face = &self.faces[0];
        let scale = size / face.height_unscaled();
        let width = self.path(text, size).1;
        (
            width,
            face.ascent_unscaled() * scale,
            -face.descent_unscaled() * scale,
        )
    }

    /// Fills `text` with its baseline at (`x`, `y`), aligned as asked, turned `degrees`
    /// clockwise about the anchor.
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        &self,
        canvas: &mut Canvas,
        text: &str,
        x: f32,
        y: f32,
        size: f32,
        align: Align,
        degrees: f32,
        paint: &Paint,
    ) {
        let (Some(path), width) = self.path(text, size) else {
            return;
        };
        let dx = match align {
            Align::Left => 0.0,
            Align::Centre => -width / 2.0,
            Align::Right => -width,
        };
        let transform = canvas
            .t
            .pre_translate(x, y)
            .pre_rotate(degrees)
            .pre_translate(dx, 0.0);
        canvas.fill_with(&path, paint, transform);
    }
}

/// A legend entry's text (12 px, ink), one line every 15 px from `(x, y)`.
pub(super) fn legend_text(canvas: &mut Canvas, fonts: &Fonts, lines: &[&str], (x, y): (f32, f32)) {
    for (i, text) in lines.iter().enumerate() {
        fonts.draw(
            canvas,
            text,
            x,
            y + 15.0 * i as f32,
            12.0,
            Align::Left,
            0.0,
            &paint(INK),
        );
    }
}

/// A grid line down the plot at `px` in `colour`, with its tick's `label` under the plot.
pub(super) fn x_tick(
    canvas: &mut Canvas,
    fonts: &Fonts,
    plot: &Plot,
    px: f32,
    label: &str,
    colour: [u8; 3],
) {
    line(
        canvas,
        (px, plot.top),
        (px, plot.bottom),
        colour,
        &stroke(1.0),
    );
    fonts.draw(
        canvas,
        label,
        px,
        plot.bottom + 17.0,
        12.0,
        Align::Centre,
        0.0,
        &paint(INK),
    );
}

/// A chart's title: 17 px, ink, from `x` on the chart's first line.
pub(super) fn title(canvas: &mut Canvas, fonts: &Fonts, text: &str, x: f32) {
    fonts.draw(canvas, text, x, 26.0, 17.0, Align::Left, 0.0, &paint(INK));
}

/// An axis's name under the plot: 13 px, ink, centred at `(x, y)`.
pub(super) fn axis_name(canvas: &mut Canvas, fonts: &Fonts, text: &str, (x, y): (f32, f32)) {
    fonts.draw(canvas, text, x, y, 13.0, Align::Centre, 0.0, &paint(INK));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Text leaves ink where it was drawn and nowhere else; blank text leaves none.
    #[test]
    fn text_is_drawn_where_asked() {
        let fonts = Fonts::load().unwrap();
        let ink = |text: &str| {
            let mut canvas = Canvas::new(200, 40, 1.0).unwrap();
            let mut paint = Paint::default();
            paint.set_color_rgba8(0, 0, 0, 255);
            fonts.draw(
                &mut canvas,
                text,
                100.0,
                30.0,
                20.0,
                Align::Centre,
                0.0,
                &paint,
            );
            let inked: Vec<(u32, u32)> = (0..40)
                .flat_map(|y| (0..200).map(move |x| (x, y)))
                .filter(|&(x, y)| canvas.pixmap.pixel(x, y).unwrap().red() < 128)
                .collect();
            inked
        };
        let word = ink("FLIP ×10² ≤");
        // Measured: 176 pixels over half covered (Ubuntu Light is thin), all within the
        // centred text's box.
        assert!(word.len() > 150, "{} pixels", word.len());
        let width = fonts.path("FLIP ×10² ≤", 20.0).1;
        for &(x, y) in &word {
            assert!(
                (x as f32 - 100.0).abs() <= width / 2.0 + 1.0 && y <= 32,
                "{x},{y}"
            );
        }
        // Every glyph has an outline in one of the faces (no .notdef boxes in the charts).
        for c in "FLIP×²≤–·0123456789.abcdefghijklmnopqrstuvwxyz()%:/".chars() {
            assert_ne!(fonts.glyph(c).1 .0, 0, "{c:?}");
        }
        // Negative control: no text, no ink.
        assert!(ink(" ").is_empty());
    }
}
