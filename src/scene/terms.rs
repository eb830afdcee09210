//! The Phong terms a view draws: the playground's live toggles (docs/playground.md#what-the-view-shows)
//! and the Methods tab's terms one at a time both turn a term off here, and only here, by
//! darkening what lights it — the scene's ambient L_a, every light's L_d, every light's L_s —
//! so a term is off for every material alike, glTF ones included. The mirror reflection
//! (k_r ⊙ E) and the emission k_e are not Phong's terms and stay as they are.

use super::Scene;

/// Which of I = k_a ⊙ L_a + Σ f_att·spot·(k_d ⊙ L_d max(0, n·l) + k_s ⊙ L_s (…)^α) are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Terms {
    pub ambient: bool,
    pub diffuse: bool,
    pub specular: bool,
}

impl Default for Terms {
    fn default() -> Self {
        Self::ALL
    }
}

impl Terms {
    pub const ALL: Terms = Terms {
        ambient: true,
        diffuse: true,
        specular: true,
    };

    /// Whether every term is drawn (the scene as it is).
    pub fn all(self) -> bool {
        self == Self::ALL
    }

    /// `scene` with the terms that are off darkened at their light.
    pub fn apply(self, scene: &mut Scene) {
        if !self.ambient {
            scene.ambient = [0.0; 3];
        }
        for light in &mut scene.lights {
            if !self.diffuse {
                light.diffuse = [0.0; 3];
            }
            if !self.specular {
                light.specular = [0.0; 3];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_term_off_leaves_the_others_as_they_were() {
        let scene = crate::scene::parse_scene(
            r#"{"ambient": [0.2, 0.3, 0.4],
                "lights": [{"type": "point", "position": [1, 2, 3], "diffuse": [0.9, 0.8, 0.7], "specular": [0.6, 0.5, 0.4]},
                           {"type": "directional", "direction": [0, -1, 0]}],
                "objects": [{"mesh": {"sphere": {}}}]}"#,
        )
        .expect("scene");
        let mut all = scene.clone();
        Terms::ALL.apply(&mut all);
        assert_eq!(all, scene, "all on changes nothing");
        for (terms, ambient, diffuse, specular) in [
            (
                Terms {
                    ambient: false,
                    ..Terms::ALL
                },
                false,
                true,
                true,
            ),
            (
                Terms {
                    diffuse: false,
                    ..Terms::ALL
                },
                true,
                false,
                true,
            ),
            (
                Terms {
                    specular: false,
                    ..Terms::ALL
                },
                true,
                true,
                false,
            ),
        ] {
            let mut s = scene.clone();
            terms.apply(&mut s);
            assert_eq!(s.ambient == scene.ambient, ambient, "{terms:?}");
            assert_eq!(s.ambient == [0.0; 3], !ambient, "{terms:?}");
            for (l, before) in s.lights.iter().zip(&scene.lights) {
                assert_eq!(l.diffuse == before.diffuse, diffuse, "{terms:?}");
                assert_eq!(l.diffuse == [0.0; 3], !diffuse, "{terms:?}");
                assert_eq!(l.specular == before.specular, specular, "{terms:?}");
                assert_eq!(l.specular == [0.0; 3], !specular, "{terms:?}");
                assert_eq!(l.kind, before.kind);
            }
        }
    }
}
