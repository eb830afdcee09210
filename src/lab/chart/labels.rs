//! Where a chart's text labels go. Each label is tried beside its marker in a few positions,
//! best first (right of it and a little up, where every label went before; then below, to the
//! left, above, under, one line further), and takes the first that stays in the plot and meets
//! no label placed before it, no marker and nothing else kept clear (the budget's label).
//! Greedy, in the order given; a label with no clear position is left off (the chart's hover
//! names every marker). Pure geometry in chart units, so it is tested without drawing.

/// An axis-aligned box: `left` ≤ `right`, `top` ≤ `bottom` (y down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelBox {
    pub left: f32,
    pub top: f32,
    pub right: f32,
    pub bottom: f32,
}

impl LabelBox {
    /// The square of half-side `r` around `(x, y)` (a marker's footprint).
    pub fn around((x, y): (f32, f32), r: f32) -> Self {
        LabelBox {
            left: x - r,
            top: y - r,
            right: x + r,
            bottom: y + r,
        }
    }

    /// Whether the two share any area (touching edges do not).
    pub fn intersects(&self, o: &LabelBox) -> bool {
        self.left < o.right && o.left < self.right && self.top < o.bottom && o.top < self.bottom
    }

    /// Whether `self` lies within `o`.
    pub fn inside(&self, o: &LabelBox) -> bool {
        self.left >= o.left && self.right <= o.right && self.top >= o.top && self.bottom <= o.bottom
    }

    /// The box with every coordinate times `s` (chart units to PNG pixels).
    pub fn scaled(&self, s: f32) -> Self {
        LabelBox {
            left: self.left * s,
            top: self.top * s,
            right: self.right * s,
            bottom: self.bottom * s,
        }
    }
}

/// A line of text's extent: its width, and its ascent and descent from the baseline (both ≥ 0).
pub type Extent = (f32, f32, f32);

/// A placed label: its baseline's left end and the box its text fills.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placed {
    pub x: f32,
    pub y: f32,
    pub rect: LabelBox,
}

/// The box of text of `extent` whose baseline starts at `(x, y)`.
pub fn text_box((x, y): (f32, f32), (w, a, d): Extent) -> LabelBox {
    LabelBox {
        left: x,
        top: y - a,
        right: x + w,
        bottom: y + d,
    }
}

/// Where the chart put every label before this layout: right of the marker, 6 px up, whatever
/// else was there. Kept for the tests' control (it overlaps on close markers).
pub fn naive((x, y): (f32, f32)) -> (f32, f32) {
    (x + 7.0, y - 6.0)
}

/// The baselines a label of `extent` may take beside a marker at `(x, y)` whose footprint has
/// half-side `r`, best first.
fn candidates((x, y): (f32, f32), (w, a, d): Extent, r: f32) -> [(f32, f32); 10] {
    let gap = 2.0;
    let line = a + d + 1.0;
    let (right, left) = (x + r + gap, x - r - gap - w);
    let up = naive((x, y)).1;
    // Below the centre: the box's top just under the centre line.
    let down = y + 3.0 + a;
    [
        naive((x, y)),
        (right, down),
        (left, up),
        (left, down),
        (x - w / 2.0, y - r - gap - d),
        (x - w / 2.0, y + r + gap + a),
        (right, up - line),
        (right, down + line),
        (left, up - line),
        (left, down + line),
    ]
}

/// Places the labels `(anchor, extent)` in the order given: each at the first of its
/// [`candidates`] that lies inside `bounds` and meets neither a label placed before it nor any of
/// `keep_clear` (every marker's footprint, the budget's label). `None` where none does.
pub fn place(
    labels: &[((f32, f32), Extent)],
    r: f32,
    keep_clear: &[LabelBox],
    bounds: LabelBox,
) -> Vec<Option<Placed>> {
    let mut taken: Vec<LabelBox> = Vec::new();
    labels
        .iter()
        .map(|&(at, extent)| {
            let placed = candidates(at, extent, r)
                .into_iter()
                .map(|(x, y)| Placed {
                    x,
                    y,
                    rect: text_box((x, y), extent),
                })
                .find(|p| {
                    p.rect.inside(&bounds)
                        && !taken
                            .iter()
                            .chain(keep_clear)
                            .any(|b| b.intersects(&p.rect))
                });
            if let Some(p) = placed {
                taken.push(p.rect);
            }
            placed
        })
        .collect()
}

/// The first pair of boxes that share area, if any.
pub fn first_overlap(boxes: &[LabelBox]) -> Option<(usize, usize)> {
    (0..boxes.len()).find_map(|i| {
        (i + 1..boxes.len())
            .find(|&j| boxes[i].intersects(&boxes[j]))
            .map(|j| (i, j))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXTENT: Extent = (52.0, 9.0, 2.0);
    const PLOT: LabelBox = LabelBox {
        left: 0.0,
        top: 0.0,
        right: 400.0,
        bottom: 300.0,
    };

    /// The comparator itself: overlapping boxes intersect, touching and apart ones do not.
    #[test]
    fn boxes_intersect_only_when_they_share_area() {
        let a = LabelBox::around((10.0, 10.0), 5.0);
        assert!(a.intersects(&a));
        assert!(a.intersects(&LabelBox::around((18.0, 12.0), 5.0)));
        // Negative controls: touching (the edge at x = 15) and apart.
        assert!(!a.intersects(&LabelBox::around((20.0, 10.0), 5.0)));
        assert!(!a.intersects(&LabelBox::around((10.0, 40.0), 5.0)));
        assert_eq!(
            first_overlap(&[a, LabelBox::around((40.0, 40.0), 5.0)]),
            None
        );
        assert_eq!(
            first_overlap(&[a, LabelBox::around((40.0, 40.0), 5.0), a]),
            Some((0, 2))
        );
    }

    /// Two markers 4 px apart (gouraud 16 and gouraud 32 on the sweep's chart): the naive
    /// places overlap, the layout's do not, and neither covers a marker.
    #[test]
    fn close_markers_get_labels_that_do_not_overlap() {
        let anchors = [(200.0, 150.0), (203.0, 154.0)];
        let naive_boxes: Vec<LabelBox> = anchors
            .iter()
            .map(|&a| text_box(naive(a), EXTENT))
            .collect();
        assert!(
            first_overlap(&naive_boxes).is_some(),
            "the control does not overlap"
        );
        let markers: Vec<LabelBox> = anchors.iter().map(|&a| LabelBox::around(a, 6.0)).collect();
        let placed = place(&anchors.map(|a| (a, EXTENT)), 6.0, &markers, PLOT);
        let boxes: Vec<LabelBox> = placed.iter().map(|p| p.unwrap().rect).collect();
        assert_eq!(first_overlap(&boxes), None, "{boxes:?}");
        for b in &boxes {
            assert!(b.inside(&PLOT));
            assert!(
                markers.iter().all(|m| !m.intersects(b)),
                "{b:?} covers a marker"
            );
        }
        // A lone marker keeps the place it always had.
        let alone = place(&[((100.0, 100.0), EXTENT)], 6.0, &[], PLOT);
        assert_eq!(
            (alone[0].unwrap().x, alone[0].unwrap().y),
            naive((100.0, 100.0))
        );
    }

    /// Twenty markers on one spot: some labels are left off, none of those placed overlap, and
    /// a label never leaves the plot (a marker at its right edge is labelled on its left).
    #[test]
    fn a_crowd_leaves_labels_off_rather_than_overlapping() {
        let anchors: Vec<(f32, f32)> = (0..20)
            .map(|i| (200.0 + (i % 3) as f32, 150.0 + (i % 2) as f32))
            .collect();
        let labels: Vec<_> = anchors.iter().map(|&a| (a, EXTENT)).collect();
        let placed = place(&labels, 6.0, &[], PLOT);
        let boxes: Vec<LabelBox> = placed.iter().flatten().map(|p| p.rect).collect();
        assert!(
            boxes.len() < 20 && boxes.len() >= 8,
            "{} placed",
            boxes.len()
        );
        assert_eq!(first_overlap(&boxes), None);
        let edge = place(&[((395.0, 150.0), EXTENT)], 6.0, &[], PLOT)[0].unwrap();
        assert!(
            edge.rect.inside(&PLOT) && edge.rect.right < 395.0,
            "{edge:?}"
        );
    }
}
