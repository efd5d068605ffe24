//! Stroke fonts for the symbols the robot reads: digits 0–8 and letters A–I and Z (000 scores
//! these two sets; 9 is left out as a rotated 6). Each glyph has a few hand-made variants, drawn
//! as polylines in a box of height 1 (y up), in the usual stroke order and direction.

use nalgebra::Vector2;

/// The classes, in network output order.
pub const CLASSES: [&str; 19] = [
    "0", "1", "2", "3", "4", "5", "6", "7", "8", "A", "B", "C", "D", "E", "F", "G", "H", "I", "Z",
];

/// Index of the first letter in [`CLASSES`].
pub const FIRST_LETTER: usize = 9;

/// A glyph: strokes of points.
pub type Glyph = Vec<Vec<Vector2<f64>>>;

fn v(x: f64, y: f64) -> Vector2<f64> {
    Vector2::new(x, y)
}

fn line(pts: &[(f64, f64)]) -> Vec<Vector2<f64>> {
    pts.iter().map(|&(x, y)| v(x, y)).collect()
}

/// An elliptic arc from `a0` to `a1` degrees (counter-clockwise when a1 > a0).
fn arc(cx: f64, cy: f64, rx: f64, ry: f64, a0: f64, a1: f64) -> Vec<Vector2<f64>> {
    let n = ((a1 - a0).abs() / 10.0).ceil().max(2.0) as usize;
    (0..=n)
        .map(|i| {
            let a = (a0 + (a1 - a0) * i as f64 / n as f64).to_radians();
            v(cx + rx * a.cos(), cy + ry * a.sin())
        })
        .collect()
}

fn join(mut a: Vec<Vector2<f64>>, b: Vec<Vector2<f64>>) -> Vec<Vector2<f64>> {
    a.extend(b);
    a
}

/// A family of drawings. Training draws from both; the held-out test writes with glyphs of its
/// own ([`super::heldout`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// The first drawings: two or three plain print forms per class.
    Print,
    /// More forms for training variety: open and closed 4s, crossed 7s and Zs, serifs, cursive
    /// forms, one-stroke and many-stroke orders.
    Varied,
}

/// The drawings of class `class` in the families training uses.
pub fn training_variants(class: usize) -> Vec<Glyph> {
    let mut v = variants(class);
    v.extend(varied(class));
    v
}

/// The drawings of one family.
pub fn family_variants(family: Family, class: usize) -> Vec<Glyph> {
    match family {
        Family::Print => variants(class),
        Family::Varied => varied(class),
    }
}

/// The variants of class `class` (index into [`CLASSES`]) in [`Family::Print`].
pub fn variants(class: usize) -> Vec<Glyph> {
    match CLASSES.get(class).copied().unwrap_or("") {
        "0" => vec![
            vec![arc(0.35, 0.5, 0.33, 0.5, 90.0, 450.0)],
            vec![arc(0.35, 0.5, 0.3, 0.5, 100.0, 470.0)],
        ],
        "1" => vec![
            vec![line(&[(0.1, 1.0), (0.1, 0.0)])],
            vec![line(&[(0.0, 0.75), (0.22, 1.0), (0.22, 0.0)])],
            vec![
                line(&[(0.0, 0.8), (0.22, 1.0), (0.22, 0.0)]),
                line(&[(0.02, 0.0), (0.42, 0.0)]),
            ],
        ],
        "2" => vec![
            vec![join(
                arc(0.35, 0.7, 0.33, 0.3, 160.0, -30.0),
                line(&[(0.0, 0.0), (0.7, 0.0)]),
            )],
            vec![join(
                arc(0.35, 0.72, 0.32, 0.28, 150.0, -40.0),
                line(&[(0.05, 0.02), (0.72, 0.0)]),
            )],
        ],
        "3" => vec![
            vec![join(
                arc(0.33, 0.75, 0.3, 0.25, 150.0, -90.0),
                arc(0.33, 0.26, 0.35, 0.26, 90.0, -150.0),
            )],
            vec![
                line(&[(0.0, 1.0), (0.65, 1.0), (0.25, 0.55)])
                    .into_iter()
                    .chain(arc(0.3, 0.28, 0.36, 0.28, 70.0, -160.0))
                    .collect(),
            ],
        ],
        "4" => vec![
            vec![
                line(&[(0.5, 1.0), (0.0, 0.32), (0.75, 0.32)]),
                line(&[(0.55, 0.7), (0.55, 0.0)]),
            ],
            vec![
                line(&[(0.1, 1.0), (0.02, 0.4), (0.75, 0.4)]),
                line(&[(0.55, 1.0), (0.55, 0.0)]),
            ],
        ],
        "5" => vec![
            vec![join(
                line(&[(0.65, 1.0), (0.1, 1.0), (0.05, 0.55)]),
                arc(0.33, 0.32, 0.33, 0.32, 130.0, -150.0),
            )],
            vec![
                join(
                    line(&[(0.1, 1.0), (0.05, 0.55)]),
                    arc(0.33, 0.32, 0.34, 0.32, 130.0, -150.0),
                ),
                line(&[(0.1, 1.0), (0.65, 1.0)]),
            ],
        ],
        "6" => vec![
            vec![join(
                arc(0.42, 0.55, 0.38, 0.45, 60.0, 180.0),
                arc(0.35, 0.27, 0.3, 0.27, 180.0, 540.0),
            )],
            vec![join(
                line(&[(0.55, 1.0), (0.1, 0.4)]),
                arc(0.35, 0.25, 0.28, 0.25, 150.0, 510.0),
            )],
        ],
        "7" => vec![
            vec![line(&[(0.0, 1.0), (0.7, 1.0), (0.25, 0.0)])],
            vec![
                line(&[(0.0, 1.0), (0.7, 1.0), (0.3, 0.0)]),
                line(&[(0.2, 0.5), (0.65, 0.5)]),
            ],
            vec![line(&[(0.0, 0.88), (0.05, 1.0), (0.7, 1.0), (0.35, 0.0)])],
        ],
        "8" => vec![vec![eight(0.0)], vec![eight(0.08)]],
        "A" => vec![
            vec![
                line(&[(0.0, 0.0), (0.4, 1.0), (0.8, 0.0)]),
                line(&[(0.16, 0.4), (0.64, 0.4)]),
            ],
            vec![
                line(&[(0.4, 1.0), (0.0, 0.0)]),
                line(&[(0.4, 1.0), (0.8, 0.0)]),
                line(&[(0.18, 0.45), (0.62, 0.45)]),
            ],
        ],
        "B" => vec![
            vec![
                line(&[(0.0, 1.0), (0.0, 0.0)]),
                join(
                    join(
                        line(&[(0.0, 1.0), (0.3, 1.0)]),
                        arc(0.3, 0.76, 0.26, 0.24, 90.0, -90.0),
                    ),
                    join(
                        line(&[(0.3, 0.52), (0.34, 0.52)]),
                        join(arc(0.34, 0.26, 0.3, 0.26, 90.0, -90.0), line(&[(0.0, 0.0)])),
                    ),
                ),
            ],
            vec![join(
                line(&[(0.0, 0.0), (0.0, 1.0), (0.3, 1.0)]),
                join(
                    arc(0.3, 0.76, 0.25, 0.24, 90.0, -90.0),
                    join(arc(0.32, 0.26, 0.3, 0.26, 90.0, -90.0), line(&[(0.0, 0.0)])),
                ),
            )],
        ],
        "C" => vec![
            vec![arc(0.45, 0.5, 0.45, 0.5, 50.0, 310.0)],
            vec![arc(0.42, 0.5, 0.42, 0.5, 70.0, 300.0)],
        ],
        "D" => vec![
            vec![
                line(&[(0.0, 1.0), (0.0, 0.0)]),
                join(
                    line(&[(0.0, 1.0), (0.25, 1.0)]),
                    join(arc(0.25, 0.5, 0.45, 0.5, 90.0, -90.0), line(&[(0.0, 0.0)])),
                ),
            ],
            vec![join(
                line(&[(0.0, 0.0), (0.0, 1.0), (0.2, 1.0)]),
                join(arc(0.2, 0.5, 0.5, 0.5, 90.0, -90.0), line(&[(0.0, 0.0)])),
            )],
        ],
        "E" => vec![
            vec![
                line(&[(0.6, 1.0), (0.0, 1.0), (0.0, 0.0), (0.6, 0.0)]),
                line(&[(0.0, 0.5), (0.45, 0.5)]),
            ],
            vec![
                line(&[(0.0, 1.0), (0.0, 0.0)]),
                line(&[(0.0, 1.0), (0.6, 1.0)]),
                line(&[(0.0, 0.5), (0.45, 0.5)]),
                line(&[(0.0, 0.0), (0.6, 0.0)]),
            ],
        ],
        "F" => vec![
            vec![
                line(&[(0.6, 1.0), (0.0, 1.0), (0.0, 0.0)]),
                line(&[(0.0, 0.52), (0.45, 0.52)]),
            ],
            vec![
                line(&[(0.0, 1.0), (0.0, 0.0)]),
                line(&[(0.0, 1.0), (0.6, 1.0)]),
                line(&[(0.0, 0.52), (0.42, 0.52)]),
            ],
        ],
        "G" => vec![
            vec![join(
                arc(0.45, 0.5, 0.45, 0.5, 50.0, 360.0),
                line(&[(0.9, 0.45), (0.5, 0.45)]),
            )],
            vec![join(
                arc(0.45, 0.5, 0.45, 0.5, 60.0, 340.0),
                line(&[(0.9, 0.4), (0.55, 0.4)]),
            )],
        ],
        "H" => vec![
            vec![
                line(&[(0.0, 1.0), (0.0, 0.0)]),
                line(&[(0.65, 1.0), (0.65, 0.0)]),
                line(&[(0.0, 0.5), (0.65, 0.5)]),
            ],
            vec![
                line(&[(0.0, 1.0), (0.0, 0.0)]),
                line(&[(0.0, 0.5), (0.65, 0.5)]),
                line(&[(0.65, 1.0), (0.65, 0.0)]),
            ],
        ],
        "I" => vec![
            vec![line(&[(0.0, 1.0), (0.0, 0.0)])],
            vec![line(&[(0.0, 1.0), (0.0, 0.0)])],
            vec![
                line(&[(0.2, 1.0), (0.2, 0.0)]),
                line(&[(0.0, 1.0), (0.4, 1.0)]),
                line(&[(0.0, 0.0), (0.4, 0.0)]),
            ],
        ],
        "Z" => vec![
            vec![line(&[(0.0, 1.0), (0.7, 1.0), (0.0, 0.0), (0.7, 0.0)])],
            vec![
                line(&[(0.0, 1.0), (0.7, 1.0), (0.0, 0.0), (0.75, 0.0)]),
                line(&[(0.15, 0.5), (0.55, 0.5)]),
            ],
        ],
        _ => Vec::new(),
    }
}

/// The drawings of [`Family::Varied`]: forms the print family lacks.
fn varied(class: usize) -> Vec<Glyph> {
    match CLASSES.get(class).copied().unwrap_or("") {
        "0" => vec![
            vec![arc(0.35, 0.5, 0.33, 0.5, 90.0, -270.0)],
            vec![arc(0.33, 0.5, 0.28, 0.5, 60.0, 440.0)],
        ],
        "1" => vec![
            vec![
                line(&[(0.2, 1.0), (0.2, 0.0)]),
                line(&[(0.0, 0.0), (0.4, 0.0)]),
            ],
            vec![line(&[(0.0, 0.7), (0.25, 1.0), (0.25, 0.0)])],
            // the continental 1: a long flag from about half height
            vec![line(&[(0.0, 0.58), (0.36, 1.0), (0.36, 0.0)])],
        ],
        "2" => vec![
            vec![line(&[
                (0.05, 0.88),
                (0.3, 1.0),
                (0.6, 0.86),
                (0.0, 0.0),
                (0.7, 0.0),
            ])],
            vec![join(
                join(
                    arc(0.35, 0.7, 0.33, 0.3, 170.0, -40.0),
                    line(&[(0.05, 0.08)]),
                ),
                join(
                    arc(0.15, 0.08, 0.1, 0.08, 180.0, 360.0),
                    line(&[(0.7, 0.03)]),
                ),
            )],
        ],
        "3" => vec![
            vec![
                arc(0.3, 0.75, 0.3, 0.25, 150.0, -90.0),
                arc(0.3, 0.25, 0.33, 0.25, 90.0, -150.0),
            ],
            vec![join(
                line(&[(0.05, 1.0), (0.65, 1.0), (0.3, 0.58)]),
                arc(0.35, 0.3, 0.35, 0.3, 100.0, -170.0),
            )],
        ],
        "4" => vec![
            vec![
                line(&[(0.5, 1.0), (0.0, 0.35), (0.75, 0.35)]),
                line(&[(0.5, 1.0), (0.5, 0.0)]),
            ],
            vec![
                line(&[(0.15, 1.0), (0.05, 0.35), (0.8, 0.35)]),
                line(&[(0.6, 0.8), (0.6, 0.0)]),
            ],
        ],
        "5" => vec![
            vec![
                line(&[
                    (0.1, 1.0),
                    (0.05, 0.55),
                    (0.45, 0.6),
                    (0.62, 0.4),
                    (0.6, 0.15),
                    (0.4, 0.0),
                    (0.0, 0.08),
                ]),
                line(&[(0.1, 1.0), (0.62, 1.0)]),
            ],
            vec![join(
                line(&[(0.62, 0.98), (0.1, 1.0), (0.06, 0.5)]),
                arc(0.3, 0.28, 0.3, 0.28, 120.0, -170.0),
            )],
        ],
        "6" => vec![
            vec![join(
                arc(0.4, 0.5, 0.38, 0.5, 70.0, 180.0),
                arc(0.35, 0.3, 0.32, 0.3, 180.0, 540.0),
            )],
            vec![join(
                line(&[(0.5, 1.0), (0.2, 0.6)]),
                arc(0.33, 0.28, 0.28, 0.28, 160.0, 520.0),
            )],
        ],
        "7" => vec![
            vec![line(&[
                (0.0, 1.0),
                (0.7, 1.0),
                (0.5, 0.6),
                (0.38, 0.3),
                (0.32, 0.0),
            ])],
            vec![line(&[(0.0, 0.85), (0.0, 1.0), (0.7, 1.0), (0.3, 0.0)])],
            vec![
                line(&[(0.25, 0.5), (0.65, 0.5)]),
                line(&[(0.0, 1.0), (0.7, 1.0), (0.35, 0.0)]),
            ],
        ],
        "8" => vec![
            vec![
                arc(0.35, 0.75, 0.22, 0.25, 270.0, -90.0),
                arc(0.35, 0.27, 0.28, 0.27, 90.0, 450.0),
            ],
            vec![eight(-0.06)],
        ],
        "A" => vec![
            vec![
                line(&[(0.0, 0.0), (0.4, 1.0), (0.8, 0.0)]),
                line(&[(0.22, 0.55), (0.58, 0.55)]),
            ],
            vec![
                join(
                    join(
                        line(&[(0.05, 0.0), (0.1, 0.75)]),
                        arc(0.4, 0.75, 0.3, 0.25, 180.0, 0.0),
                    ),
                    line(&[(0.7, 0.75), (0.75, 0.0)]),
                ),
                line(&[(0.1, 0.4), (0.72, 0.4)]),
            ],
        ],
        "B" => vec![
            vec![
                line(&[(0.0, 1.0), (0.0, 0.0)]),
                line(&[
                    (0.0, 1.0),
                    (0.45, 0.95),
                    (0.5, 0.75),
                    (0.4, 0.55),
                    (0.0, 0.52),
                    (0.55, 0.45),
                    (0.6, 0.2),
                    (0.45, 0.02),
                    (0.0, 0.0),
                ]),
            ],
            vec![join(
                line(&[(0.0, 0.0), (0.0, 1.0), (0.25, 1.0)]),
                join(
                    arc(0.25, 0.8, 0.2, 0.2, 90.0, -90.0),
                    join(arc(0.3, 0.3, 0.35, 0.3, 90.0, -90.0), line(&[(0.0, 0.0)])),
                ),
            )],
        ],
        "C" => vec![
            vec![arc(0.45, 0.5, 0.45, 0.5, 300.0, 60.0)],
            vec![arc(0.42, 0.5, 0.4, 0.5, 30.0, 320.0)],
        ],
        "D" => vec![
            vec![line(&[
                (0.0, 0.0),
                (0.0, 1.0),
                (0.45, 0.95),
                (0.7, 0.7),
                (0.7, 0.3),
                (0.45, 0.05),
                (0.0, 0.0),
            ])],
            vec![
                line(&[(0.05, 1.0), (0.05, 0.0)]),
                join(
                    line(&[(-0.05, 1.0), (0.3, 1.0)]),
                    join(arc(0.3, 0.5, 0.4, 0.5, 90.0, -90.0), line(&[(0.0, 0.0)])),
                ),
            ],
        ],
        "E" => vec![
            vec![join(
                arc(0.35, 0.75, 0.3, 0.23, 20.0, 270.0),
                arc(0.35, 0.27, 0.33, 0.27, 90.0, 340.0),
            )],
            vec![line(&[
                (0.6, 1.0),
                (0.0, 1.0),
                (0.0, 0.5),
                (0.45, 0.5),
                (0.0, 0.5),
                (0.0, 0.0),
                (0.6, 0.0),
            ])],
        ],
        "F" => vec![
            vec![
                line(&[(0.1, 0.0), (0.1, 1.0), (0.65, 1.0)]),
                line(&[(-0.05, 0.5), (0.45, 0.5)]),
            ],
            vec![
                line(&[(0.1, 0.0), (0.12, 0.85), (0.2, 0.98), (0.65, 1.0)]),
                line(&[(0.0, 0.45), (0.45, 0.47)]),
            ],
        ],
        "G" => vec![
            vec![
                join(arc(0.45, 0.5, 0.45, 0.5, 50.0, 350.0), line(&[(0.9, 0.05)])),
                line(&[(0.55, 0.42), (0.9, 0.42)]),
            ],
            vec![
                arc(0.45, 0.5, 0.45, 0.5, 50.0, 360.0),
                line(&[(0.5, 0.45), (0.95, 0.45)]),
            ],
        ],
        "H" => vec![
            vec![line(&[
                (0.0, 1.0),
                (0.0, 0.0),
                (0.0, 0.5),
                (0.65, 0.5),
                (0.65, 1.0),
                (0.65, 0.0),
            ])],
            vec![
                line(&[(0.0, 1.0), (0.0, 0.0)]),
                line(&[(0.65, 1.0), (0.65, 0.0)]),
                line(&[(-0.05, 0.6), (0.7, 0.6)]),
            ],
        ],
        "I" => vec![
            vec![line(&[
                (0.0, 1.0),
                (0.4, 1.0),
                (0.2, 1.0),
                (0.2, 0.0),
                (0.0, 0.0),
                (0.4, 0.0),
            ])],
            vec![line(&[(0.0, 0.0), (0.02, 1.0)])],
        ],
        "Z" => vec![
            vec![line(&[
                (0.0, 0.85),
                (0.02, 1.0),
                (0.7, 1.0),
                (0.0, 0.0),
                (0.72, 0.0),
            ])],
            vec![
                line(&[(0.0, 1.0), (0.7, 1.0), (0.0, 0.0), (0.7, 0.0)]),
                line(&[(0.1, 0.45), (0.6, 0.55)]),
            ],
            vec![line(&[
                (0.0, 1.0),
                (0.7, 1.0),
                (0.05, 0.02),
                (0.3, 0.08),
                (0.5, 0.0),
                (0.75, 0.05),
            ])],
        ],
        _ => Vec::new(),
    }
}

/// A figure eight drawn in one stroke from the top, `lean` shifting the upper loop to the right.
fn eight(lean: f64) -> Vec<Vector2<f64>> {
    (0..=48)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / 48.0;
            let y = 0.5 + 0.5 * t.cos();
            // the lower loop a little wider than the upper one
            let w = if y < 0.5 { 0.36 } else { 0.3 };
            v(0.35 + lean * (y - 0.5) - w * (2.0 * t).sin() * 0.9, y)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_class_has_variants_of_finite_points_in_the_box() {
        for (c, name) in CLASSES.iter().enumerate() {
            let vs = training_variants(c);
            assert!(varied(c).len() >= 2, "class {name}");
            assert!(!vs.is_empty(), "class {name}");
            for g in vs {
                assert!(!g.is_empty());
                for s in g {
                    assert!(s.len() >= 2, "class {name}");
                    for p in s {
                        assert!(
                            p.x > -0.1 && p.x < 1.1 && p.y > -0.1 && p.y < 1.1,
                            "class {name} point {p:?}"
                        );
                    }
                }
            }
        }
    }
}
