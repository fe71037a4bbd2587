//! Semantic checks that serde cannot express: ranges, orderings, cross-references and the
//! structure the analytic IK relies on. Each problem names its key path and what is allowed.

use super::check::Checker;
use super::schema::*;
use crate::firmware_limit::FIRMWARE_LIMIT_DEG;
use crate::joint::Joint;
use crate::number_text::number;

/// `sim.render.light_level` (and `visarm sim render --light`), 1.0 nominal.
pub const SIM_LIGHT_LEVEL_RANGE: (f64, f64) = (0.05, 4.0);
/// `sim.cube_count` (and `--cubes`): more do not fit the board reliably.
pub const SIM_MAX_CUBES: u32 = 12;
/// `sim.arm.bias_deg.*` (and `--sim-bias`): largest assembly bias modelled, deg either way.
pub const SIM_BIAS_LIMIT_DEG: f64 = 15.0;
/// `sim.arm.gain.*`: the servo scales modelled (a hobby servo is within a few percent).
pub const SIM_GAIN_RANGE: (f64, f64) = (0.8, 1.2);
/// `joints.*.gain`: the servo scales the planner corrects for (a hobby servo is within a few
/// percent; the simulator models as much), ratio.
pub const JOINT_GAIN_RANGE: [f64; 2] = [0.8, 1.2];
/// `sim.arm.dh_error.a_mm`/`d_mm`: largest link-length error modelled, mm either way.
pub const SIM_DH_LENGTH_ERROR_MM: f64 = 20.0;
/// `sim.arm.dh_error.alpha_deg` and `sim.arm.mount_error.rotation_rpy_deg`, deg either way.
pub const SIM_ANGLE_ERROR_DEG: f64 = 10.0;
/// `sim.arm.mount_error.translation_mm`, mm either way.
pub const SIM_MOUNT_ERROR_MM: f64 = 30.0;

/// All problems of a parsed config; empty when it is usable.
pub fn validate(config: &Config) -> Vec<super::check::Problem> {
    let mut c = Checker::default();
    if config.backend == Backend::Sim && config.sim.is_none() {
        c.fail(
            "backend",
            "\"sim\" needs a [sim] section: copy it from the shipped config/visarm.toml",
        );
    }
    joints(&mut c, config);
    gripper(&mut c, config);
    dh(&mut c, &config.dh);
    ik(&mut c, config);
    poses(&mut c, config);
    corrections(&mut c, &config.corrections);
    safety_and_serial(&mut c, config);
    camera(&mut c, &config.camera);
    board(&mut c, &config.board);
    colors(&mut c, config);
    motion_and_sort(&mut c, config);
    c.extend(super::pick::validate(&config.pick));
    c.extend(super::calibration::validate(&config.calibration));
    super::grasp::validate(&mut c, &config.vision.grasp);
    super::servo::validate(&mut c, &config.sort.servo);
    c.extend(super::vision::validate(config));
    c.extend(super::workspace::validate(config));
    if let Some(sim) = &config.sim {
        sim_world(&mut c, sim);
        sim_arm(&mut c, &sim.arm);
        sim_gripper(&mut c, sim);
        sim_render(&mut c, &sim.render);
    }
    c.extend(super::console::problems(&config.console));
    c.extend(super::firmware::problems(&config.firmware));
    if let Some(sim) = &config.sim {
        // The simulated servos cannot turn faster than [sim.arm] allows: no firmware limit may.
        for (i, v) in config.firmware.speed_deg_per_s.iter().enumerate() {
            if f64::from(*v) > sim.arm.servo_speed_deg_per_s {
                c.fail(
                    format!("firmware.speed_deg_per_s[{i}]"),
                    format!(
                        "{v} deg/s is faster than the servos turn (sim.arm.servo_speed_deg_per_s = {})",
                        sim.arm.servo_speed_deg_per_s
                    ),
                );
            }
        }
    }
    c.into_problems()
}

fn joints(c: &mut Checker, config: &Config) {
    let mut seen = [None::<Joint>; 6];
    for joint in Joint::ALL {
        let j = config.joints.get(joint);
        let path = |key: &str| format!("joints.{}.{key}", joint.key());
        match seen.get_mut(j.channel as usize) {
            Some(slot @ None) => *slot = Some(joint),
            Some(Some(other)) => c.fail(
                path("channel"),
                format!("channel {} is already used by joints.{other}", j.channel),
            ),
            None => c.fail(
                path("channel"),
                format!("{} is not a servo channel: use 0..5", j.channel),
            ),
        }
        c.sign(&path("direction"), j.direction);
        c.within(&path("offset_deg"), j.offset_deg, -45.0, 45.0, "deg");
        c.within(
            &path("gain"),
            j.gain,
            JOINT_GAIN_RANGE[0],
            JOINT_GAIN_RANGE[1],
            "(true joint deg per servo deg)",
        );
        c.within(
            &path("min_deg"),
            j.min_deg,
            -f64::from(FIRMWARE_LIMIT_DEG),
            f64::from(FIRMWARE_LIMIT_DEG),
            "deg (the servo's range)",
        );
        c.within(
            &path("max_deg"),
            j.max_deg,
            -f64::from(FIRMWARE_LIMIT_DEG),
            f64::from(FIRMWARE_LIMIT_DEG),
            "deg (the servo's range)",
        );
        if j.min_deg >= j.max_deg {
            c.fail(
                path("min_deg"),
                format!(
                    "min_deg {} must be below max_deg {}",
                    number(j.min_deg),
                    number(j.max_deg)
                ),
            );
        }
    }
}

fn joint_range(c: &mut Checker, config: &Config, joint: Joint, path: &str, value: f64) {
    let j = config.joints.get(joint);
    c.within(
        path,
        value,
        j.min_deg,
        j.max_deg,
        &format!("deg (joints.{joint} limits)"),
    );
}

fn gripper(c: &mut Checker, config: &Config) {
    let g = &config.gripper;
    joint_range(c, config, Joint::Gripper, "gripper.open_deg", g.open_deg);
    joint_range(
        c,
        config,
        Joint::Gripper,
        "gripper.closed_deg",
        g.closed_deg,
    );
    joint_range(c, config, Joint::Gripper, "gripper.hold_deg", g.hold_deg);
}

/// The longest DH link length or offset, mm: a metre is several times any link of a desktop
/// arm (the shipped ones are 96..155 mm), and it keeps FK's products far from overflow.
const MAX_LINK_MM: f64 = 1000.0;

/// The analytic IK assumes a base joint about the vertical, a planar shoulder-elbow-pitch chain
/// and a wrist roll along the approach: the alphas and zero lengths below pin that structure.
fn dh(c: &mut Checker, rows: &[DhRow; 5]) {
    const ALPHA_DEG: [f64; 5] = [90.0, 0.0, 0.0, 90.0, 0.0];
    for (i, (row, alpha_deg)) in rows.iter().zip(ALPHA_DEG).enumerate() {
        let p = |key: &str| format!("dh[{i}].{key}");
        for (key, value) in [("a_mm", row.a_mm), ("d_mm", row.d_mm)] {
            c.non_negative(&p(key), value, "mm");
            if value > MAX_LINK_MM {
                c.fail(
                    p(key),
                    format!(
                        "{} is outside the allowed range 0..{MAX_LINK_MM} mm (a desktop arm's link)",
                        number(value)
                    ),
                );
            }
        }
        c.sign(&p("theta_sign"), row.theta_sign);
        c.within(
            &p("theta_offset_deg"),
            row.theta_offset_deg,
            -180.0,
            180.0,
            "deg",
        );
        if c.finite(&p("alpha_deg"), row.alpha_deg) && row.alpha_deg != alpha_deg {
            c.fail(
                p("alpha_deg"),
                format!(
                    "{} is not supported: this arm's row {} needs alpha_deg = {}",
                    row.alpha_deg,
                    i + 1,
                    alpha_deg
                ),
            );
        }
    }
    let must_be_zero = [
        ("dh[0].a_mm", rows[0].a_mm),
        ("dh[1].d_mm", rows[1].d_mm),
        ("dh[2].d_mm", rows[2].d_mm),
        ("dh[3].d_mm", rows[3].d_mm),
        ("dh[4].a_mm", rows[4].a_mm),
    ];
    for (path, value) in must_be_zero {
        if value != 0.0 {
            c.fail(
                path,
                format!(
                    "{} is not supported: the analytic IK needs 0 here",
                    number(value)
                ),
            );
        }
    }
    for (path, value) in [("dh[1].a_mm", rows[1].a_mm), ("dh[2].a_mm", rows[2].a_mm)] {
        if value == 0.0 {
            c.fail(
                path,
                "must be greater than 0 mm (upper arm and forearm lengths)",
            );
        }
    }
}

fn ik(c: &mut Checker, config: &Config) {
    let ik = &config.ik;
    c.within("ik.pitch_min_deg", ik.pitch_min_deg, -90.0, 180.0, "deg");
    c.within("ik.pitch_max_deg", ik.pitch_max_deg, -90.0, 180.0, "deg");
    if ik.pitch_min_deg >= ik.pitch_max_deg {
        c.fail("ik.pitch_min_deg", "must be below ik.pitch_max_deg");
    }
    c.within("ik.pitch_step_deg", ik.pitch_step_deg, 0.1, 30.0, "deg");
    c.within("ik.fk_tolerance_mm", ik.fk_tolerance_mm, 0.001, 50.0, "mm");
    joint_range(
        c,
        config,
        Joint::WristRoll,
        "ik.wrist_roll_deg",
        ik.wrist_roll_deg,
    );
}

fn poses(c: &mut Checker, config: &Config) {
    for (name, pose) in [
        ("home_deg", &config.poses.home_deg),
        ("survey_deg", &config.poses.survey_deg),
    ] {
        for (i, (joint, angle)) in Joint::ARM.into_iter().zip(pose).enumerate() {
            let path = format!("poses.{name}[{i}]");
            joint_range(c, config, joint, &path, *angle);
            servo_reach(c, config, joint, &path, *angle);
        }
    }
}

/// A named pose the offsets push past the firmware's servo range could never be reached:
/// every run would stop at its first move.
fn servo_reach(c: &mut Checker, config: &Config, joint: Joint, path: &str, angle: f64) {
    let j = config.joints.get(joint);
    let servo = j.servo_from_joint(angle);
    let limit = f64::from(FIRMWARE_LIMIT_DEG);
    if servo.is_finite() && servo.round().abs() > limit {
        c.fail(
            path,
            format!(
                "{joint} at {angle} deg needs servo {servo:.1} deg with joints.{joint}.offset_deg \
                 {:+}, past the firmware's -{limit}..{limit} deg: change the pose or the offset",
                j.offset_deg
            ),
        );
    }
}

fn corrections(c: &mut Checker, list: &[Correction]) {
    for (i, corr) in list.iter().enumerate() {
        let p = |key: &str| format!("corrections[{i}].{key}");
        if corr.joint == Joint::Gripper {
            c.fail(
                p("joint"),
                "'gripper' is not an arm joint: use base, shoulder, elbow, wrist_pitch or wrist_roll",
            );
        }
        c.within(&p("add_deg"), corr.add_deg, -30.0, 30.0, "deg");
        match (corr.below_mm, corr.above_mm) {
            (Some(v), None) => {
                c.finite(&p("below_mm"), v);
            }
            (None, Some(v)) => {
                c.finite(&p("above_mm"), v);
            }
            _ => c.fail(p("below_mm"), "give exactly one of below_mm or above_mm"),
        }
    }
}

/// Upper bounds of the serial timings, ms: far above any real board, low enough that a wrong
/// value is refused rather than turning a time-out into a hang.
const MAX_BOOT_MS: u64 = 60_000;
const MAX_PAUSE_MS: u64 = 10_000;
/// The longest modelled SET, ms: a stop waits for the segment in flight, so this bounds how late
/// a stop can land.
const MAX_SEGMENT_MS: u64 = 10_000;
/// The Uno has 2 KB of RAM in all: no receive buffer is larger.
const MAX_RX_BUFFER_BYTES: u64 = 2048;

fn safety_and_serial(c: &mut Checker, config: &Config) {
    let s = &config.safety;
    c.within("safety.max_step_deg", s.max_step_deg, 1.0, 180.0, "deg");
    let serial = &config.serial;
    if serial.port.trim().is_empty() {
        c.fail("serial.port", "must name a device such as /dev/ttyACM0");
    }
    c.count(
        "serial.baud",
        u64::from(serial.baud),
        300,
        2_000_000,
        "baud (the original firmware uses 115200)",
    );
    c.count("serial.step_ms", serial.step_ms, 1, 1000, "ms");
    c.count(
        "serial.boot_timeout_ms",
        serial.boot_timeout_ms,
        1,
        MAX_BOOT_MS,
        "ms",
    );
    c.count(
        "serial.bootloader_ms",
        serial.bootloader_ms,
        0,
        MAX_PAUSE_MS,
        "ms",
    );
    c.count(
        "serial.boot_banner_ms",
        serial.boot_banner_ms,
        0,
        MAX_PAUSE_MS,
        "ms",
    );
    c.count(
        "serial.reopen_pause_ms",
        serial.reopen_pause_ms,
        0,
        MAX_PAUSE_MS,
        "ms",
    );
    c.count(
        "serial.reply_margin_ms",
        serial.reply_margin_ms,
        1,
        MAX_BOOT_MS,
        "ms (replies take time to arrive)",
    );
    // "SET -90 -90 -90 -90 -90 -90\n" is 28 bytes: the buffer must hold at least one command.
    c.count(
        "serial.rx_buffer_bytes",
        serial.rx_buffer_bytes as u64,
        32,
        MAX_RX_BUFFER_BYTES,
        "bytes (at least one SET line, at most the Uno's 2 KB of RAM)",
    );
    c.count(
        "serial.tx_buffer_bytes",
        serial.tx_buffer_bytes as u64,
        2,
        MAX_RX_BUFFER_BYTES,
        "bytes (at most the Uno's 2 KB of RAM)",
    );
    // The line must hold one SET line and cannot be larger than the RAM.
    c.count(
        "serial.line_capacity_bytes",
        serial.line_capacity_bytes as u64,
        32,
        MAX_RX_BUFFER_BYTES,
        "bytes (at least one SET line, at most the Uno's 2 KB of RAM)",
    );
    c.count(
        "safety.max_segment_ms",
        s.max_segment_ms,
        1,
        MAX_SEGMENT_MS,
        "ms (it bounds how late a stop lands)",
    );
    // The gate splits long moves down to 1 degree on every channel if it must: that SET takes
    // (1 + 1) steps on each of the six channels, so a segment must fit 12 steps.
    let min_segment = 12 * serial.step_ms.min(1000);
    if s.max_segment_ms < min_segment {
        c.fail(
            "safety.max_segment_ms",
            format!(
                "{} ms is shorter than a 1-degree SET on all six channels ({min_segment} ms at {} ms per step)",
                s.max_segment_ms, serial.step_ms
            ),
        );
    }
    let boot = serial.bootloader_ms.saturating_add(serial.boot_banner_ms);
    if serial.boot_timeout_ms < boot {
        c.fail(
            "serial.boot_timeout_ms",
            format!(
                "{} ms is shorter than the boot itself (bootloader_ms + boot_banner_ms = {boot} ms)",
                serial.boot_timeout_ms,
            ),
        );
    }
    if !(serial.early_ready_ratio > 0.0 && serial.early_ready_ratio < 1.0) {
        c.fail(
            "serial.early_ready_ratio",
            format!(
                "{} must lie strictly between 0 and 1",
                serial.early_ready_ratio
            ),
        );
    }
}

/// The largest image, px: 4K UHD. A frame is width x height x 3 bytes, and the renderer and
/// the vision keep several, so the size is bounded like any other memory.
pub const MAX_IMAGE_PX: (u32, u32) = (3840, 2160);

/// The field of view of any lens across the image, deg: a focal length outside what these
/// give is a wrong unit or a typo, and near 0 px every projection overflows (1e-300 px made
/// the renderer's bounds infinite and panicked it).
pub const FIELD_OF_VIEW_DEG: (f64, f64) = (1.0, 170.0);

/// The focal lengths, px, that give [`FIELD_OF_VIEW_DEG`] across `size_px`, rounded outwards.
fn focal_range_px(size_px: u32) -> (f64, f64) {
    let half = f64::from(size_px) / 2.0;
    let focal = |fov_deg: f64| half / (fov_deg / 2.0).to_radians().tan();
    (
        focal(FIELD_OF_VIEW_DEG.1).floor(),
        focal(FIELD_OF_VIEW_DEG.0).ceil(),
    )
}

fn camera(c: &mut Checker, cam: &Camera) {
    c.count(
        "camera.width_px",
        u64::from(cam.width_px),
        1,
        u64::from(MAX_IMAGE_PX.0),
        "px",
    );
    c.count(
        "camera.height_px",
        u64::from(cam.height_px),
        1,
        u64::from(MAX_IMAGE_PX.1),
        "px",
    );
    if !(1..=240).contains(&cam.fps) {
        c.fail(
            "camera.fps",
            format!("{} is outside 1..240 frames per second", cam.fps),
        );
    }
    for (key, focal, size) in [
        ("camera.fx_px", cam.fx_px, cam.width_px),
        ("camera.fy_px", cam.fy_px, cam.height_px),
    ] {
        let (lo, hi) = focal_range_px(size);
        c.within(
            key,
            focal,
            lo,
            hi,
            &format!(
                "px (a field of view of {}..{} deg across {size} px)",
                FIELD_OF_VIEW_DEG.0, FIELD_OF_VIEW_DEG.1
            ),
        );
    }
    c.within(
        "camera.cx_px",
        cam.cx_px,
        0.0,
        f64::from(cam.width_px),
        "px (inside the image)",
    );
    c.within(
        "camera.cy_px",
        cam.cy_px,
        0.0,
        f64::from(cam.height_px),
        "px (inside the image)",
    );
    for (i, k) in cam.distortion.iter().enumerate() {
        c.within(&format!("camera.distortion[{i}]"), *k, -10.0, 10.0, "");
    }
    if !(1..=5).contains(&cam.mount.frame) {
        c.fail(
            "camera.mount.frame",
            format!("{} is not a DH frame: use 1..5", cam.mount.frame),
        );
    }
    for (i, v) in cam.mount.translation_mm.iter().enumerate() {
        c.within(
            &format!("camera.mount.translation_mm[{i}]"),
            *v,
            -500.0,
            500.0,
            "mm",
        );
    }
    for (i, v) in cam.mount.rotation_rpy_deg.iter().enumerate() {
        c.within(
            &format!("camera.mount.rotation_rpy_deg[{i}]"),
            *v,
            -360.0,
            360.0,
            "deg",
        );
    }
}

fn board(c: &mut Checker, b: &Board) {
    for (key, n) in [
        ("board.squares_x", b.squares_x),
        ("board.squares_y", b.squares_y),
    ] {
        if !(3..=40).contains(&n) {
            c.fail(key, format!("{n} is outside 3..40 squares"));
        }
    }
    c.positive("board.square_mm", b.square_mm, "mm");
    let r = nalgebra::Matrix3::from_rows(&b.to_robot.rotation.map(nalgebra::RowVector3::from));
    let orthonormal = (r * r.transpose() - nalgebra::Matrix3::identity())
        .abs()
        .max()
        < 1e-6;
    if !r.iter().all(|v| v.is_finite()) || !orthonormal || (r.determinant() - 1.0).abs() > 1e-6 {
        c.fail(
            "board.to_robot.rotation",
            "must be a proper rotation matrix (orthonormal rows, determinant +1)",
        );
    }
    for (i, v) in b.to_robot.translation_mm.iter().enumerate() {
        c.within(
            &format!("board.to_robot.translation_mm[{i}]"),
            *v,
            -2000.0,
            2000.0,
            "mm",
        );
    }
}

fn colors(c: &mut Checker, config: &Config) {
    if config.colors.is_empty() {
        c.fail(
            "colors",
            "define at least one colour class, e.g. [colors.red]",
        );
    }
    for (name, class) in &config.colors {
        if !(1..=4).contains(&class.hsv.len()) {
            c.fail(format!("colors.{name}.hsv"), "give 1 to 4 HSV ranges");
        }
        for (i, r) in class.hsv.iter().enumerate() {
            let p = format!("colors.{name}.hsv[{i}]");
            if r.h[1] > 179 {
                c.fail(
                    format!("{p}.h"),
                    format!("hue {} is above 179 (OpenCV hue runs 0..179)", r.h[1]),
                );
            }
            for (ch, [lo, hi]) in [("h", r.h), ("s", r.s), ("v", r.v)] {
                if lo > hi {
                    c.fail(
                        format!("{p}.{ch}"),
                        format!("[{lo}, {hi}]: the low end must not exceed the high end"),
                    );
                }
            }
        }
        if !config.bins.contains_key(name) {
            c.fail(
                format!("colors.{name}"),
                format!(
                    "colour '{name}' has no bin: add `{name} = [x_mm, y_mm, z_mm]` under [bins]"
                ),
            );
        }
    }
    for (name, pos) in &config.bins {
        if !config.colors.contains_key(name) {
            c.fail(
                format!("bins.{name}"),
                format!("bin '{name}' has no colour class [colors.{name}]"),
            );
        }
        for (i, v) in pos.iter().enumerate() {
            c.within(&format!("bins.{name}[{i}]"), *v, -1000.0, 1000.0, "mm");
        }
    }
}

fn motion_and_sort(c: &mut Checker, config: &Config) {
    let m = &config.motion;
    c.positive("motion.pick_z_mm", m.pick_z_mm, "mm");
    let approach_finite = c.finite("motion.approach_z_mm", m.approach_z_mm);
    let transit_finite = c.finite("motion.transit_z_mm", m.transit_z_mm);
    if approach_finite && m.approach_z_mm <= m.pick_z_mm {
        c.fail(
            "motion.approach_z_mm",
            format!(
                "{} must be above pick_z_mm {}",
                m.approach_z_mm, m.pick_z_mm
            ),
        );
    }
    if transit_finite && approach_finite && m.transit_z_mm < m.approach_z_mm {
        c.fail(
            "motion.transit_z_mm",
            format!(
                "{} must not be below approach_z_mm {}",
                m.transit_z_mm, m.approach_z_mm
            ),
        );
    }
    if !(1..=20).contains(&config.sort.max_attempts) {
        c.fail(
            "sort.max_attempts",
            format!("{} is outside 1..20", config.sort.max_attempts),
        );
    }
}

fn sim_world(c: &mut Checker, sim: &Sim) {
    if sim.cube_count > SIM_MAX_CUBES {
        c.fail(
            "sim.cube_count",
            format!(
                "{} is outside the allowed range 0..{SIM_MAX_CUBES} cubes (more do not fit the board reliably)",
                sim.cube_count
            ),
        );
    }
    c.within("sim.cube_size_mm", sim.cube_size_mm, 5.0, 60.0, "mm");
    c.within("sim.cube_mass_g", sim.cube_mass_g, 0.0, 500.0, "g");
    c.within("sim.cube_gap_mm", sim.cube_gap_mm, 0.0, 50.0, "mm");
    c.within("sim.bin_radius_mm", sim.bin_radius_mm, 1.0, 300.0, "mm");
    if !(1..=49).contains(&sim.physics_tick_ms) {
        c.fail(
            "sim.physics_tick_ms",
            format!(
                "{} is outside 1..49 ms (a tick must be shorter than one firmware step)",
                sim.physics_tick_ms
            ),
        );
    }
}

fn sim_arm(c: &mut Checker, arm: &SimArm) {
    let b = &arm.bias_deg;
    for (key, v) in [
        ("base", b.base),
        ("shoulder", b.shoulder),
        ("elbow", b.elbow),
        ("wrist_pitch", b.wrist_pitch),
        ("wrist_roll", b.wrist_roll),
    ] {
        c.within(
            &format!("sim.arm.bias_deg.{key}"),
            v,
            -SIM_BIAS_LIMIT_DEG,
            SIM_BIAS_LIMIT_DEG,
            "deg",
        );
    }
    for (key, v) in Joint::ARM.into_iter().zip(arm.gain.as_array()) {
        c.within(
            &format!("sim.arm.gain.{}", key.key()),
            v,
            SIM_GAIN_RANGE.0,
            SIM_GAIN_RANGE.1,
            "(true joint deg per servo deg)",
        );
    }
    let e = &arm.dh_error;
    for (name, row, limit, unit) in [
        ("a_mm", e.a_mm, SIM_DH_LENGTH_ERROR_MM, "mm"),
        ("d_mm", e.d_mm, SIM_DH_LENGTH_ERROR_MM, "mm"),
        ("alpha_deg", e.alpha_deg, SIM_ANGLE_ERROR_DEG, "deg"),
    ] {
        for (i, v) in row.into_iter().enumerate() {
            c.within(
                &format!("sim.arm.dh_error.{name}[{i}]"),
                v,
                -limit,
                limit,
                unit,
            );
        }
    }
    let m = &arm.mount_error;
    for (i, v) in m.translation_mm.into_iter().enumerate() {
        let path = format!("sim.arm.mount_error.translation_mm[{i}]");
        c.within(&path, v, -SIM_MOUNT_ERROR_MM, SIM_MOUNT_ERROR_MM, "mm");
    }
    for (i, v) in m.rotation_rpy_deg.into_iter().enumerate() {
        let path = format!("sim.arm.mount_error.rotation_rpy_deg[{i}]");
        c.within(&path, v, -SIM_ANGLE_ERROR_DEG, SIM_ANGLE_ERROR_DEG, "deg");
    }
    c.within(
        "sim.arm.shoulder_compliance_deg_per_kg_m",
        arm.shoulder_compliance_deg_per_kg_m,
        0.0,
        500.0,
        "deg per kg m",
    );
    c.within("sim.arm.camera_mass_g", arm.camera_mass_g, 0.0, 1000.0, "g");
    c.within("sim.arm.backlash_deg", arm.backlash_deg, 0.0, 5.0, "deg");
    c.within("sim.arm.deadband_deg", arm.deadband_deg, 0.0, 5.0, "deg");
    c.within(
        "sim.arm.joint_noise_deg",
        arm.joint_noise_deg,
        0.0,
        2.0,
        "deg",
    );
    c.within(
        "sim.arm.servo_speed_deg_per_s",
        arm.servo_speed_deg_per_s,
        10.0,
        2000.0,
        "deg/s",
    );
}

fn sim_gripper(c: &mut Checker, sim: &Sim) {
    let g = &sim.gripper;
    c.within("sim.gripper.open_gap_mm", g.open_gap_mm, 1.0, 150.0, "mm");
    if g.open_gap_mm.is_finite()
        && sim.cube_size_mm.is_finite()
        && g.open_gap_mm <= sim.cube_size_mm
    {
        c.fail(
            "sim.gripper.open_gap_mm",
            format!(
                "{} mm must be wider than sim.cube_size_mm ({} mm), or no cube fits between the open jaws",
                g.open_gap_mm, sim.cube_size_mm
            ),
        );
    }
    c.within(
        "sim.gripper.pad_depth_mm",
        g.pad_depth_mm,
        -100.0,
        200.0,
        "mm",
    );
    c.within(
        "sim.gripper.finger_length_mm",
        g.finger_length_mm,
        1.0,
        200.0,
        "mm",
    );
    c.within(
        "sim.gripper.finger_width_mm",
        g.finger_width_mm,
        1.0,
        100.0,
        "mm",
    );
    c.within(
        "sim.gripper.finger_thickness_mm",
        g.finger_thickness_mm,
        1.0,
        50.0,
        "mm",
    );
    c.within(
        "sim.gripper.across_tol_mm",
        g.across_tol_mm,
        0.0,
        50.0,
        "mm",
    );
    c.within("sim.gripper.along_tol_mm", g.along_tol_mm, 0.0, 50.0, "mm");
    c.within(
        "sim.gripper.height_tol_mm",
        g.height_tol_mm,
        0.0,
        50.0,
        "mm",
    );
    c.within("sim.gripper.yaw_tol_deg", g.yaw_tol_deg, 0.0, 45.0, "deg");
    c.within("sim.gripper.miss_push_mm", g.miss_push_mm, 0.0, 50.0, "mm");
}

fn sim_render(c: &mut Checker, r: &SimRender) {
    c.within(
        "sim.render.light_level",
        r.light_level,
        SIM_LIGHT_LEVEL_RANGE.0,
        SIM_LIGHT_LEVEL_RANGE.1,
        "(1.0 nominal)",
    );
    c.within(
        "sim.render.color_temperature_k",
        r.color_temperature_k,
        2000.0,
        12000.0,
        "K",
    );
    c.within(
        "sim.render.light_azimuth_deg",
        r.light_azimuth_deg,
        -360.0,
        360.0,
        "deg",
    );
    c.within(
        "sim.render.light_elevation_deg",
        r.light_elevation_deg,
        5.0,
        90.0,
        "deg",
    );
    c.within(
        "sim.render.pixel_noise_sigma",
        r.pixel_noise_sigma,
        0.0,
        50.0,
        "grey levels",
    );
    if r.blur_passes > 5 {
        c.fail(
            "sim.render.blur_passes",
            format!("{} is outside the allowed range 0..5 passes", r.blur_passes),
        );
    }
    c.within(
        "sim.render.color_jitter",
        r.color_jitter,
        0.0,
        0.2,
        "(fraction)",
    );
    c.within(
        "sim.render.paper_margin_mm",
        r.paper_margin_mm,
        0.0,
        100.0,
        "mm",
    );
}
