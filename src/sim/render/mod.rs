//! The camera renderer: from the world and the arm's true pose to a distorted 1280x720 BGR
//! frame, as the wrist camera would see it.
//!
//! Per frame: the table/board pass (one ray-plane intersection per pixel from a ray table
//! precomputed with the lens distortion inverted), solid boxes for the cubes and the jaw
//! fingers (only inside their projected rectangles, against a depth buffer), optional
//! distractors, a binomial blur and sensor noise.

mod boxes;
mod distractors;
mod markers;
mod post;
mod rays;
mod shading;
mod table;

pub use boxes::SolidBox;
pub use markers::{MarkerSheet, PrintedMarker};
pub use rays::RayTable;
pub use shading::{Shading, temperature_tint_bgr};

use super::arm_model::TrueArmState;
use super::paint::hsv_to_bgr;
use super::rng::SimRng;
use super::world::{CubePlace, World};
use crate::camera::Frame;
use crate::config::{Config, SimRender};
use crate::joint::ArmJointsDeg;
use crate::kinematics::DhChain;
use crate::workspace::{CameraMount, Lens};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// Random-stream tags of the per-frame effects.
const PIXEL_NOISE_STREAM: u64 = 3;
const DISTRACTOR_STREAM: u64 = 4;

/// How a frame looks: light, sensor, distractors and surface colours, as `[sim.render]` gives
/// them (the CLI overrides the light and the distractors).
pub type RenderOptions = SimRender;

impl SimRender {
    fn shading(&self) -> Shading {
        Shading::new(
            self.light_level,
            self.color_temperature_k,
            self.light_azimuth_deg,
            self.light_elevation_deg,
        )
    }
}

/// Everything fixed between frames: intrinsics, the ray table, the mount and the chain.
#[derive(Debug, Clone)]
pub struct Renderer {
    pub camera: Lens,
    pub mount: CameraMount,
    pub chain: DhChain,
    /// The ArUco markers on the paper margin (none unless `sim.render.markers`).
    pub markers: MarkerSheet,
    rays: RayTable,
}

/// Why a renderer could not be built.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// OpenCV could not draw a marker of `[workspace.aruco]` (validation keeps the ids in the
    /// dictionary, so this is OpenCV itself failing).
    #[error("cannot print the [workspace.aruco] markers: {0}")]
    Markers(#[from] opencv::Error),
}

impl Renderer {
    pub fn new(config: &Config) -> Result<Renderer, RenderError> {
        let camera = Lens::from_config(&config.camera);
        let rays = RayTable::new(&camera);
        Ok(Renderer {
            // The simulated camera sees from where the arm truly is: its true links and
            // bracket (`[sim.arm]` dh_error and mount_error), not the model's.
            mount: super::true_geometry::true_mount(config),
            chain: super::true_geometry::true_chain(config),
            markers: MarkerSheet::from_config(config)?,
            camera,
            rays,
        })
    }

    /// Camera-to-robot transform at joint angles `q` (deg): the one place the simulator
    /// composes where its camera truly is (the arm's true joints through its true links and bracket,
    /// `[sim.arm]` dh_error and mount_error).
    pub fn camera_pose(&self, q: &ArmJointsDeg) -> Isometry3<f64> {
        self.mount.camera_to_robot(&self.chain, q)
    }

    /// Pixel (with distortion) of a robot-frame point seen from `camera_to_robot`.
    pub fn project(
        &self,
        camera_to_robot: &Isometry3<f64>,
        p_robot: &Point3<f64>,
    ) -> Option<[f64; 2]> {
        self.camera.project(&(camera_to_robot.inverse() * p_robot))
    }

    /// One frame of `world` from where the arm truly is. `seed` drives the noise and the
    /// distractors: the same inputs and seed give the same bytes.
    pub fn render(
        &self,
        world: &World,
        arm: &TrueArmState,
        options: &RenderOptions,
        seed: u64,
    ) -> Frame {
        let (w, h) = (self.rays.width_px, self.rays.height_px);
        let mut bgr = vec![0u8; w * h * 3];
        let mut depth = vec![0f32; w * h];
        let cam = self.camera_pose(&arm.joints_deg);
        let shading = options.shading();
        table::draw_table(
            &self.rays,
            &cam,
            &world.board,
            &shading,
            options,
            &self.markers,
            &mut bgr,
            &mut depth,
        );
        for solid in scene_boxes(world, arm, &self.chain, options) {
            boxes::draw_box(
                &solid,
                &self.camera,
                &self.rays,
                &cam,
                &shading,
                &mut bgr,
                &mut depth,
            );
        }
        if options.distractors {
            let mut rng = SimRng::stream(seed, DISTRACTOR_STREAM);
            let gain = (options.light_level as f32).min(1.5);
            distractors::draw_distractors(&mut bgr, w, h, gain, &mut rng);
        }
        let mut scratch = Vec::new();
        for _ in 0..options.blur_passes {
            post::blur_pass(&mut bgr, w, h, &mut scratch);
        }
        post::add_noise(
            &mut bgr,
            options.pixel_noise_sigma,
            &mut SimRng::stream(seed, PIXEL_NOISE_STREAM),
        );
        Frame {
            width_px: w as u32,
            height_px: h as u32,
            bgr,
            seq: 0,
            timestamp_ms: 0,
        }
    }

    /// The table and board only, without boxes or post-processing (a benchmark baseline).
    pub fn render_table_only(
        &self,
        world: &World,
        arm: &TrueArmState,
        options: &RenderOptions,
    ) -> Frame {
        let (w, h) = (self.rays.width_px, self.rays.height_px);
        let mut bgr = vec![0u8; w * h * 3];
        let mut depth = vec![0f32; w * h];
        let cam = self.camera_pose(&arm.joints_deg);
        table::draw_table(
            &self.rays,
            &cam,
            &world.board,
            &options.shading(),
            options,
            &self.markers,
            &mut bgr,
            &mut depth,
        );
        Frame {
            width_px: w as u32,
            height_px: h as u32,
            bgr,
            seq: 0,
            timestamp_ms: 0,
        }
    }
}

/// The boxes in view: cubes on the table or in the jaws, and the two jaw fingers.
pub fn scene_boxes(
    world: &World,
    arm: &TrueArmState,
    chain: &DhChain,
    options: &RenderOptions,
) -> Vec<SolidBox> {
    let half = world.cube_size_mm / 2.0;
    let mut out: Vec<SolidBox> = world
        .cubes
        .iter()
        .filter(|c| matches!(c.place, CubePlace::Table | CubePlace::Held))
        .map(|c| SolidBox {
            pose: c.pose,
            half_mm: Vector3::repeat(half),
            base_bgr: hsv_to_bgr(c.paint),
        })
        .collect();
    let g = &world.gripper;
    let tool = arm.tool_pose(chain);
    let jaw_colour = options.jaw_bgr.map(f64::from);
    let centre_z = g.finger_length_mm / 2.0;
    for side in [-1.0, 1.0] {
        let across = side * (arm.jaw_gap_mm / 2.0 + g.finger_thickness_mm / 2.0);
        out.push(SolidBox {
            pose: tool
                * Isometry3::from_parts(
                    Translation3::new(0.0, across, centre_z),
                    UnitQuaternion::identity(),
                ),
            half_mm: Vector3::new(
                g.finger_width_mm / 2.0,
                g.finger_thickness_mm / 2.0,
                g.finger_length_mm / 2.0,
            ),
            base_bgr: jaw_colour,
        });
    }
    out
}
