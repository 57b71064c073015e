//! World layouts as data: bounds, ground, obstacles, moving-obstacle spawner,
//! finish line and start region (paper Section 4.1, Fig. 3).
//!
//! A [`Layout`] is plain serde JSON so users can define their own worlds; the
//! three presets reproduce the paper's environments. [`Layout::validate`]
//! rejects inconsistent layouts with a message saying what is wrong.

use serde::{Deserialize, Serialize};

use crate::error::{Result, SascError};
use crate::limits::{MAX_COORD, MAX_OBSTACLES, MAX_SPEED};
use crate::scene::Circle;

/// Half the lander's span with legs (m), rounded up: how far an obstacle must
/// stay from the start region so that no episode starts in contact.
pub const LANDER_HALF_SPAN: f64 = 1.1;
/// Minimum height of the start region above the ground (m): the legs reach
/// about 0.66 m below the hull's centre of mass.
pub const START_MIN_HEIGHT: f64 = 1.0;

/// Which world edge moving obstacles enter from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// Enter at `x_min`, move towards +x.
    Left,
    /// Enter at `x_max`, move towards -x.
    Right,
}

/// Spawner of moving circular obstacles: one at a time, each crossing the
/// world horizontally at the lander's height when it spawns; the next one
/// spawns `delay` seconds after the previous has left the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spawner {
    /// Radius range `[lo, hi]` (m), drawn uniformly per obstacle.
    pub radius: [f64; 2],
    /// Speed range `[lo, hi]` (m/s), drawn uniformly per obstacle.
    pub speed: [f64; 2],
    /// Edge the obstacles enter from.
    pub side: Side,
    /// Pause range `[lo, hi]` (s) before each spawn (also before the first).
    #[serde(default)]
    pub delay: [f64; 2],
}

/// Axis-aligned start region of the hull's centre of mass. Episodes start at
/// rest and upright at a uniform point of it, then get Gymnasium's random push.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartRegion {
    /// `[lo, hi]` range of x (m).
    pub x: [f64; 2],
    /// `[lo, hi]` range of y (m).
    pub y: [f64; 2],
}

/// A world the lander flies in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Layout {
    /// Name reported in `info["layout"]` ("open", "moving", "passage" or custom).
    #[serde(default = "default_name")]
    pub name: String,
    /// World edges `[x_min, x_max, y_min, y_max]` (m); leaving them fails.
    pub bounds: [f64; 4],
    /// Height of the flat ground (m); the hull touching it fails.
    pub ground_y: f64,
    /// Static circular obstacles (their `velocity` must be zero).
    #[serde(default)]
    pub obstacles: Vec<Circle>,
    /// Optional moving-obstacle spawner.
    #[serde(default)]
    pub spawner: Option<Spawner>,
    /// The finish line is the vertical line `x = finish_x`; crossing it succeeds.
    pub finish_x: f64,
    /// Where episodes start.
    pub start: StartRegion,
}

fn default_name() -> String {
    "custom".to_string()
}

fn bad(msg: impl Into<String>) -> SascError {
    SascError::InvalidLayout(msg.into())
}

/// World shared by the presets: 40 m x 20 m, ground at 1 m, start near x = 6,
/// finish line at x = 34, so a crossing is about 28 m long.
fn base(name: &str) -> Layout {
    Layout {
        name: name.to_string(),
        bounds: [0.0, 40.0, 0.0, 20.0],
        ground_y: 1.0,
        obstacles: Vec::new(),
        spawner: None,
        finish_x: 34.0,
        start: StartRegion {
            x: [5.5, 6.5],
            y: [9.5, 10.5],
        },
    }
}

impl Layout {
    /// Paper Env 1: ground only.
    pub fn open() -> Layout {
        base("open")
    }

    /// Paper Env 2: circular obstacles crossing right-to-left at the lander's
    /// height, one at a time.
    pub fn moving_obstacles() -> Layout {
        Layout {
            spawner: Some(Spawner {
                radius: [1.0, 1.6],
                speed: [2.5, 4.5],
                side: Side::Right,
                delay: [0.5, 2.0],
            }),
            ..base("moving")
        }
    }

    /// Paper Env 3: two static circles leaving a 2.6 m gap centred at
    /// (20, 8); the upper one reaches above the world, the lower one into the
    /// ground, so the only way to the finish line is through the gap.
    pub fn passage() -> Layout {
        let (gx, gy, gap, r) = (20.0, 8.0, 2.6, 6.0);
        Layout {
            obstacles: vec![
                Circle {
                    center: [gx, gy - gap / 2.0 - r],
                    radius: r,
                    velocity: [0.0, 0.0],
                },
                Circle {
                    center: [gx, gy + gap / 2.0 + r],
                    radius: r,
                    velocity: [0.0, 0.0],
                },
            ],
            ..base("passage")
        }
    }

    /// A preset by name: "open", "moving" or "passage".
    pub fn preset(name: &str) -> Result<Layout> {
        match name {
            "open" => Ok(Layout::open()),
            "moving" => Ok(Layout::moving_obstacles()),
            "passage" => Ok(Layout::passage()),
            other => Err(SascError::arg(
                "name",
                "one of \"open\", \"moving\", \"passage\"",
                format!("{other:?}"),
            )),
        }
    }

    /// Parses and validates a layout from JSON.
    pub fn from_json(json: &str) -> Result<Layout> {
        let layout: Layout =
            serde_json::from_str(json).map_err(|e| bad(format!("cannot parse JSON: {e}")))?;
        layout.validate()?;
        Ok(layout)
    }

    /// Serialises the layout to JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a layout always serialises")
    }

    /// Checks the layout is consistent; the error says what is wrong.
    pub fn validate(&self) -> Result<()> {
        let finite = |name: &str, v: &[f64]| -> Result<()> {
            match v.iter().find(|x| !x.is_finite()) {
                Some(x) => Err(bad(format!("{name} must be finite, got {x}"))),
                None => Ok(()),
            }
        };
        finite("bounds", &self.bounds)?;
        finite("ground_y", &[self.ground_y])?;
        finite("finish_x", &[self.finish_x])?;
        finite("start.x", &self.start.x)?;
        finite("start.y", &self.start.y)?;
        let far = |name: &str, v: &[f64]| -> Result<()> {
            match v.iter().find(|x| x.abs() > MAX_COORD) {
                Some(x) => Err(bad(format!(
                    "{name} must lie within +-{MAX_COORD} m (sasc.limits max_coord), got {x:?}"
                ))),
                None => Ok(()),
            }
        };
        far("bounds", &self.bounds)?;
        far("ground_y", &[self.ground_y])?;
        far("finish_x", &[self.finish_x])?;
        if self.obstacles.len() > MAX_OBSTACLES {
            return Err(bad(format!(
                "at most {MAX_OBSTACLES} obstacles (sasc.limits max_obstacles), got {}",
                self.obstacles.len()
            )));
        }
        let [x0, x1, y0, y1] = self.bounds;
        if x0 >= x1 || y0 >= y1 {
            return Err(bad(format!(
                "bounds must be [x_min, x_max, y_min, y_max] with x_min < x_max and y_min < y_max, got {:?}",
                self.bounds
            )));
        }
        if self.ground_y < y0 || self.ground_y >= y1 {
            return Err(bad(format!(
                "ground_y {} must lie in [y_min, y_max) = [{y0}, {y1})",
                self.ground_y
            )));
        }
        let s = &self.start;
        if s.x[0] > s.x[1] || s.y[0] > s.y[1] {
            return Err(bad(format!(
                "start region ranges must be [lo, hi] with lo <= hi, got x {:?}, y {:?}",
                s.x, s.y
            )));
        }
        if s.x[0] <= x0 || s.x[1] >= x1 || s.y[1] >= y1 {
            return Err(bad(format!(
                "start region x {:?}, y {:?} lies outside the world {:?}",
                s.x, s.y, self.bounds
            )));
        }
        if s.y[0] < self.ground_y + START_MIN_HEIGHT {
            return Err(bad(format!(
                "start region y {:?} is below or too close to the ground (needs y >= ground_y + {START_MIN_HEIGHT} = {})",
                s.y,
                self.ground_y + START_MIN_HEIGHT
            )));
        }
        if self.finish_x <= x0 || self.finish_x >= x1 {
            return Err(bad(format!(
                "finish line x = {} lies outside the world x range ({x0}, {x1})",
                self.finish_x
            )));
        }
        if self.finish_x <= s.x[1] {
            return Err(bad(format!(
                "finish line x = {} must lie to the right of the start region x {:?}",
                self.finish_x, s.x
            )));
        }
        for (i, c) in self.obstacles.iter().enumerate() {
            finite(&format!("obstacle {i} center"), &c.center)?;
            finite(&format!("obstacle {i} radius"), &[c.radius])?;
            finite(&format!("obstacle {i} velocity"), &c.velocity)?;
            far(&format!("obstacle {i} center"), &c.center)?;
            if c.radius <= 0.0 || c.radius > MAX_COORD {
                return Err(bad(format!(
                    "obstacle {i} radius must be positive and at most {MAX_COORD} m, got {}",
                    c.radius
                )));
            }
            if c.is_moving() {
                return Err(bad(format!(
                    "obstacle {i} is static and must have zero velocity, got {:?} (use a spawner for moving obstacles)",
                    c.velocity
                )));
            }
            // Distance from the centre to the start rectangle.
            let dx = (s.x[0] - c.center[0]).max(c.center[0] - s.x[1]).max(0.0);
            let dy = (s.y[0] - c.center[1]).max(c.center[1] - s.y[1]).max(0.0);
            if (dx * dx + dy * dy).sqrt() < c.radius + LANDER_HALF_SPAN {
                return Err(bad(format!(
                    "obstacle {i} (center {:?}, radius {}) overlaps the start region x {:?}, y {:?} (the lander needs {LANDER_HALF_SPAN} m clearance)",
                    c.center, c.radius, s.x, s.y
                )));
            }
        }
        if let Some(sp) = &self.spawner {
            finite("spawner.radius", &sp.radius)?;
            finite("spawner.speed", &sp.speed)?;
            finite("spawner.delay", &sp.delay)?;
            if sp.speed[1] > MAX_SPEED {
                return Err(bad(format!(
                    "spawner.speed must be at most {MAX_SPEED} m/s (sasc.limits max_speed), got {:?}",
                    sp.speed
                )));
            }
            if sp.radius[0] <= 0.0 || sp.radius[0] > sp.radius[1] {
                return Err(bad(format!(
                    "spawner.radius must be [lo, hi] with 0 < lo <= hi, got {:?}",
                    sp.radius
                )));
            }
            if 2.0 * sp.radius[1] >= y1 - self.ground_y {
                return Err(bad(format!(
                    "spawner.radius {:?} too large for the {} m between ground and ceiling",
                    sp.radius,
                    y1 - self.ground_y
                )));
            }
            if sp.speed[0] <= 0.0 || sp.speed[0] > sp.speed[1] {
                return Err(bad(format!(
                    "spawner.speed must be [lo, hi] with 0 < lo <= hi, got {:?}",
                    sp.speed
                )));
            }
            if sp.delay[0] < 0.0 || sp.delay[0] > sp.delay[1] {
                return Err(bad(format!(
                    "spawner.delay must be [lo, hi] with 0 <= lo <= hi, got {:?}",
                    sp.delay
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_round_trip() {
        for name in ["open", "moving", "passage"] {
            let l = Layout::preset(name).unwrap();
            l.validate().unwrap();
            assert_eq!(Layout::from_json(&l.to_json()).unwrap(), l);
            assert_eq!(l.name, name);
        }
        assert!(Layout::preset("cave").is_err());
    }
}
