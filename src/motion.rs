//! Rigid wall motion (SPEC sec. 7): the pose of a wall at time t and the wall's velocity at a
//! point. The discrete boundary is built once in the body frame (the wall as placed in the scene
//! at t = 0, before any motion); each step the solver maps particles into that frame with the
//! pose, so moving a wall costs nothing per voxel.
//!
//! Every motion is x' = R(t) (x - pivot) + pivot + c(t): a rotation about the pivot, then the
//! pivot's displacement c. The velocity of the wall point at world position x' is then
//! c'(t) + omega(t) x (x' - pivot - c(t)), the exact time derivative of the pose.

use glam::{DAffine3, DQuat, DVec3, Quat, Vec3A};

/// How a wall moves.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Motion {
    #[default]
    Static,
    /// Constant angular velocity about a pivot that moves with constant acceleration, between
    /// `start` and `end` (at rest before, frozen after).
    Steady {
        linear_velocity: DVec3,
        linear_acceleration: DVec3,
        /// Axis times rate, rad/s.
        angular_velocity: DVec3,
        pivot: DVec3,
        start: f64,
        end: f64,
    },
    /// Piecewise motion through keyframes (times strictly increasing): positions linear,
    /// rotations slerped, both at constant rate within a segment; held at the first key before
    /// it and at the last key after it.
    Keyframes { pivot: DVec3, keys: Vec<Keyframe> },
    /// A sine about the placed pose, forever: s(t) = amplitude sin(2 pi frequency t + phase),
    /// a displacement along the unit `axis` (m) or, with `rotation`, an angle about `axis`
    /// through the pivot (rad).
    Oscillation {
        axis: DVec3,
        amplitude: f64,
        frequency: f64,
        phase: f64,
        rotation: bool,
        pivot: DVec3,
    },
}

/// One key of a keyframed motion: rotation about the pivot, then translation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Keyframe {
    pub t: f64,
    pub translate: DVec3,
    pub rotation: DQuat,
}

/// Rotation about x, then y, then z, in degrees (the convention of the scene's `rotate_deg`).
pub fn rotation_from_deg(deg: DVec3) -> DQuat {
    DQuat::from_rotation_z(deg.z.to_radians())
        * DQuat::from_rotation_y(deg.y.to_radians())
        * DQuat::from_rotation_x(deg.x.to_radians())
}

/// A wall's rigid state at one instant, in f64.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidState {
    pub rotation: DQuat,
    /// Where the pivot is now: pivot + c(t).
    pub centre: DVec3,
    /// c'(t).
    pub velocity: DVec3,
    /// Angular velocity, rad/s, world frame.
    pub angular_velocity: DVec3,
    pivot: DVec3,
}

impl RigidState {
    /// The translation T of x' = R x + T.
    pub fn translation(&self) -> DVec3 {
        self.centre - self.rotation * self.pivot
    }
}

impl Motion {
    pub fn is_static(&self) -> bool {
        matches!(self, Motion::Static)
    }

    /// The state at time `t`.
    pub fn state(&self, t: f64) -> RigidState {
        match self {
            Motion::Static => RigidState {
                rotation: DQuat::IDENTITY,
                centre: DVec3::ZERO,
                velocity: DVec3::ZERO,
                angular_velocity: DVec3::ZERO,
                pivot: DVec3::ZERO,
            },
            &Motion::Steady {
                linear_velocity: v,
                linear_acceleration: a,
                angular_velocity: omega,
                pivot,
                start,
                end,
            } => {
                let tau = t.clamp(start, end) - start;
                let moving = t >= start && t < end;
                RigidState {
                    rotation: DQuat::from_scaled_axis(omega * tau),
                    centre: pivot + v * tau + a * (0.5 * tau * tau),
                    velocity: if moving { v + a * tau } else { DVec3::ZERO },
                    angular_velocity: if moving { omega } else { DVec3::ZERO },
                    pivot,
                }
            }
            Motion::Keyframes { pivot, keys } => keyframe_state(*pivot, keys, t),
            &Motion::Oscillation {
                axis,
                amplitude,
                frequency,
                phase,
                rotation,
                pivot,
            } => {
                let w = 2.0 * std::f64::consts::PI * frequency;
                let angle = w * t + phase;
                let (s, rate) = (amplitude * angle.sin(), amplitude * w * angle.cos());
                oscillation_state(axis, s, rate, rotation, pivot)
            }
        }
    }

    /// An upper bound of the speed of any wall point with lever arm `radius` (see
    /// [`Motion::lever_arm`]) over
    /// [0, until]: |c'| + |omega| radius, segment by segment for keyframes, with
    /// |c'| <= |v| + |a| tau for steady motion.
    pub fn max_speed(&self, radius: f64, until: f64) -> f64 {
        match self {
            Motion::Static => 0.0,
            Motion::Steady {
                linear_velocity: v,
                linear_acceleration: a,
                angular_velocity: omega,
                start,
                end,
                ..
            } => {
                let tau = (until.min(*end) - start).max(0.0);
                v.length() + a.length() * tau + omega.length() * radius
            }
            Motion::Oscillation {
                amplitude,
                frequency,
                rotation,
                ..
            } => {
                let peak = amplitude.abs() * 2.0 * std::f64::consts::PI * frequency;
                if *rotation {
                    peak * radius
                } else {
                    peak
                }
            }
            Motion::Keyframes { keys, .. } => keys
                .windows(2)
                .map(|k| {
                    let s = self.state(0.5 * (k[0].t + k[1].t));
                    s.velocity.length() + s.angular_velocity.length() * radius
                })
                .fold(0.0, f64::max),
        }
    }

    /// The largest lever arm of `vertices` for [`Motion::max_speed`]: the distance from the
    /// rotation axis through the pivot for steady motion, from the pivot itself for keyframes
    /// (whose axis changes from segment to segment).
    pub fn lever_arm(&self, vertices: &[DVec3]) -> f64 {
        let pivot = self.pivot();
        let axis = match self {
            Motion::Steady {
                angular_velocity, ..
            } => angular_velocity.normalize_or_zero(),
            Motion::Oscillation { axis, .. } => *axis,
            _ => DVec3::ZERO,
        };
        vertices
            .iter()
            .map(|&v| {
                let r = v - pivot;
                (r - axis * r.dot(axis)).length()
            })
            .fold(0.0, f64::max)
    }

    /// The time after which the wall no longer moves (infinite for endless steady motion).
    pub fn end_time(&self) -> f64 {
        match self {
            Motion::Static => 0.0,
            Motion::Steady { end, .. } => *end,
            Motion::Keyframes { keys, .. } => keys[keys.len() - 1].t,
            Motion::Oscillation { .. } => f64::INFINITY,
        }
    }

    /// The pivot (body frame); the origin for a static wall.
    pub fn pivot(&self) -> DVec3 {
        match self {
            Motion::Static => DVec3::ZERO,
            Motion::Steady { pivot, .. }
            | Motion::Keyframes { pivot, .. }
            | Motion::Oscillation { pivot, .. } => *pivot,
        }
    }
}

/// The state of a keyframed motion at `t` (see [`Motion::Keyframes`]).
fn keyframe_state(pivot: DVec3, keys: &[Keyframe], t: f64) -> RigidState {
    let at_key = |k: &Keyframe| RigidState {
        rotation: k.rotation,
        centre: pivot + k.translate,
        velocity: DVec3::ZERO,
        angular_velocity: DVec3::ZERO,
        pivot,
    };
    let (first, last) = (&keys[0], &keys[keys.len() - 1]);
    if t <= first.t {
        return at_key(first);
    }
    if t >= last.t {
        return at_key(last);
    }
    let seg = keys.partition_point(|k| k.t <= t) - 1;
    let (k0, k1) = (&keys[seg], &keys[seg + 1]);
    let span = k1.t - k0.t;
    let s = (t - k0.t) / span;
    // slerp as (q1 q0^-1)^s q0 on the shorter arc: a constant angular velocity
    // over the segment, so velocity and pose agree exactly
    let mut delta = k1.rotation * k0.rotation.inverse();
    if delta.w < 0.0 {
        delta = -delta;
    }
    let (axis, angle) = delta.to_axis_angle();
    let omega = if angle.abs() > 0.0 {
        axis * (angle / span)
    } else {
        DVec3::ZERO
    };
    RigidState {
        rotation: (DQuat::from_scaled_axis(omega * (t - k0.t)) * k0.rotation).normalize(),
        centre: pivot + k0.translate.lerp(k1.translate, s),
        velocity: (k1.translate - k0.translate) / span,
        angular_velocity: omega,
        pivot,
    }
}

/// The state of an oscillation whose sine is at `s` and changes at `rate` (per second): a
/// displacement along `axis`, or with `rotation` an angle about it through the pivot.
fn oscillation_state(axis: DVec3, s: f64, rate: f64, rotation: bool, pivot: DVec3) -> RigidState {
    let (turn, shift) = if rotation {
        (DQuat::from_scaled_axis(axis * s), DVec3::ZERO)
    } else {
        (DQuat::IDENTITY, axis * s)
    };
    RigidState {
        rotation: turn,
        centre: pivot + shift,
        velocity: if rotation { DVec3::ZERO } else { axis * rate },
        angular_velocity: if rotation { axis * rate } else { DVec3::ZERO },
        pivot,
    }
}

/// A wall's pose and velocity field for one solver step, in f32: maps particles between the
/// world and the body frame (where the discrete boundary lives) and gives the wall velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallPose {
    rotation: Quat,
    inverse_rotation: Quat,
    translation: Vec3A,
    centre: Vec3A,
    velocity: Vec3A,
    angular_velocity: Vec3A,
}

impl WallPose {
    pub fn new(state: &RigidState) -> WallPose {
        let rotation = state.rotation.normalize().as_quat();
        WallPose {
            rotation,
            inverse_rotation: rotation.conjugate(),
            translation: state.translation().as_vec3a(),
            centre: state.centre.as_vec3a(),
            velocity: state.velocity.as_vec3a(),
            angular_velocity: state.angular_velocity.as_vec3a(),
        }
    }

    /// The same pose, standing still.
    pub fn at_rest(self) -> WallPose {
        WallPose {
            velocity: Vec3A::ZERO,
            angular_velocity: Vec3A::ZERO,
            ..self
        }
    }

    /// World position -> body frame.
    #[inline]
    pub fn to_body(&self, p: Vec3A) -> Vec3A {
        self.inverse_rotation * (p - self.translation)
    }

    /// Body frame -> world position.
    #[inline]
    pub fn to_world(&self, p: Vec3A) -> Vec3A {
        self.rotation * p + self.translation
    }

    /// World position -> body frame in f64, for geometry that needs more than f32's precision
    /// (the same pose as [`WallPose::to_body`]).
    pub fn body_from_world(&self) -> DAffine3 {
        let rotation = DQuat::from_xyzw(
            self.rotation.x as f64,
            self.rotation.y as f64,
            self.rotation.z as f64,
            self.rotation.w as f64,
        )
        .normalize();
        DAffine3::from_rotation_translation(rotation, self.translation.as_dvec3()).inverse()
    }

    /// A body-frame direction in the world.
    #[inline]
    pub fn rotate(&self, n: Vec3A) -> Vec3A {
        self.rotation * n
    }

    /// A world direction in the body frame.
    #[inline]
    pub fn unrotate(&self, n: Vec3A) -> Vec3A {
        self.inverse_rotation * n
    }

    /// Velocity of the wall point at world position `x`.
    #[inline]
    pub fn velocity_at(&self, x: Vec3A) -> Vec3A {
        self.velocity + self.angular_velocity.cross(x - self.centre)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(m: &Motion, t: f64, body: DVec3) -> DVec3 {
        let s = m.state(t);
        s.rotation * body + s.translation()
    }

    /// The velocity field must be the time derivative of the pose (central difference).
    fn check_velocity_is_derivative(m: &Motion, times: &[f64]) {
        let body = DVec3::new(0.3, -0.2, 0.7);
        let dt = 1e-6;
        for &t in times {
            let fd = (world(m, t + dt, body) - world(m, t - dt, body)) / (2.0 * dt);
            let s = m.state(t);
            let x = world(m, t, body);
            let v = s.velocity + s.angular_velocity.cross(x - s.centre);
            assert!(
                (fd - v).length() < 1e-6,
                "t = {t}: pose rate {fd}, velocity {v}"
            );
        }
    }

    /// Both oscillations: velocity is the pose's derivative, the displacement (or angle) is the
    /// sine, and the speed bound holds at the peak.
    #[test]
    fn oscillation_is_a_sine_and_its_velocity_matches_the_pose() {
        let axis = DVec3::new(1.0, 2.0, 2.0) / 3.0;
        for rotation in [false, true] {
            let m = Motion::Oscillation {
                axis,
                amplitude: 0.05,
                frequency: 1.5,
                phase: 0.4,
                rotation,
                pivot: DVec3::new(0.1, 0.0, -0.2),
            };
            check_velocity_is_derivative(&m, &[0.0, 0.13, 0.5, 0.77, 2.1]);
            let t = 0.3;
            let s = 0.05 * (2.0 * std::f64::consts::PI * 1.5 * t + 0.4).sin();
            let state = m.state(t);
            if rotation {
                let (a, angle) = state.rotation.to_axis_angle();
                assert!((a * angle - axis * s).length() < 1e-12, "{a} {angle}");
            } else {
                assert!((state.centre - DVec3::new(0.1, 0.0, -0.2) - axis * s).length() < 1e-12);
            }
            let bound = m.max_speed(1.0, 10.0);
            assert!((bound - 0.05 * 2.0 * std::f64::consts::PI * 1.5).abs() < 1e-12);
        }
    }

    #[test]
    fn steady_motion_velocity_matches_pose() {
        let m = Motion::Steady {
            linear_velocity: DVec3::new(0.5, 0.0, -0.1),
            linear_acceleration: DVec3::new(0.0, 2.0, 0.0),
            angular_velocity: DVec3::new(0.3, 1.0, -2.0),
            pivot: DVec3::new(1.0, 2.0, 3.0),
            start: 0.2,
            end: 1.5,
        };
        check_velocity_is_derivative(&m, &[0.1, 0.3, 0.9, 1.4, 2.0]);
        // pivot path: c(t) = v tau + a tau^2 / 2
        let s = m.state(1.2);
        let expected = DVec3::new(1.0 + 0.5, 2.0 + 1.0, 3.0 - 0.1);
        assert!((s.centre - expected).length() < 1e-12);
        // the pivot itself only translates
        assert!((world(&m, 1.2, DVec3::new(1.0, 2.0, 3.0)) - expected).length() < 1e-12);
    }

    #[test]
    fn keyframes_interpolate_and_agree_with_their_velocity() {
        let q = |deg: [f64; 3]| rotation_from_deg(DVec3::from_array(deg));
        let m = Motion::Keyframes {
            pivot: DVec3::new(0.0, 0.0, 1.0),
            keys: vec![
                Keyframe {
                    t: 0.0,
                    translate: DVec3::ZERO,
                    rotation: q([0.0, 0.0, 0.0]),
                },
                Keyframe {
                    t: 1.0,
                    translate: DVec3::new(1.0, 0.0, 0.0),
                    rotation: q([0.0, 0.0, 90.0]),
                },
                Keyframe {
                    t: 3.0,
                    translate: DVec3::new(1.0, 2.0, 0.0),
                    rotation: q([30.0, 0.0, 200.0]),
                },
            ],
        };
        check_velocity_is_derivative(&m, &[0.25, 0.5, 1.5, 2.9]);
        // halfway through the first segment: 45 deg about z about the pivot, half the shift
        let p = world(&m, 0.5, DVec3::new(1.0, 0.0, 1.0));
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((p - DVec3::new(0.5 + h, h, 1.0)).length() < 1e-12, "{p}");
        // keys are hit exactly, and held outside the key range
        for (t, key_t) in [(1.0, 1.0), (3.0, 3.0), (-1.0, 0.0), (5.0, 3.0)] {
            let s = m.state(t);
            let k = match &m {
                Motion::Keyframes { keys, .. } => *keys.iter().find(|k| k.t == key_t).unwrap(),
                _ => unreachable!(),
            };
            assert!(
                s.rotation.abs_diff_eq(k.rotation, 1e-12)
                    || s.rotation.abs_diff_eq(-k.rotation, 1e-12)
            );
            assert!((s.centre - DVec3::new(0.0, 0.0, 1.0) - k.translate).length() < 1e-12);
        }
        assert_eq!(m.state(5.0).velocity, DVec3::ZERO);
    }

    #[test]
    fn pose_maps_between_frames() {
        let m = Motion::Steady {
            linear_velocity: DVec3::new(1.0, 0.0, 0.0),
            linear_acceleration: DVec3::ZERO,
            angular_velocity: DVec3::new(0.0, 0.0, 1.0),
            pivot: DVec3::ZERO,
            start: 0.0,
            end: f64::INFINITY,
        };
        let pose = WallPose::new(&m.state(std::f64::consts::FRAC_PI_2));
        let body = Vec3A::new(1.0, 0.0, 0.0);
        let w = pose.to_world(body);
        let expected = Vec3A::new(std::f32::consts::FRAC_PI_2, 1.0, 0.0);
        assert!((w - expected).length() < 1e-6, "{w}");
        assert!((pose.to_body(w) - body).length() < 1e-6);
        // a wheel of radius 1 spinning at 1 rad/s about a pivot moving at 1 m/s along +x: the
        // point at +y (a quarter turn after starting at +x) moves at -1 + 1 = 0 along x
        let v = pose.velocity_at(w);
        assert!(v.length() < 1e-6, "{v}");
        let top = pose.to_world(Vec3A::new(0.0, -1.0, 0.0)); // at +x from the centre now
        let v = pose.velocity_at(top);
        assert!((v - Vec3A::new(1.0, 1.0, 0.0)).length() < 1e-6, "{top} {v}");
    }
}
