//! The tuning gauge: a registration held against the arm's model points at the joint whose
//! offset is off, in the Joints panel's bottom border; on the sort thread from a simulated
//! frame of a biased arm (no truth used), and in the real console on `--sim-bias base=3`,
//! where tuning the base's offset brings it towards zero.

use crate::console_e2e::Pane;
use crate::console_panels::at_survey;
use crate::support::{config, settled, sim};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use visarm::calibrate_arm::{Gauge, nominal, nominal_params};
use visarm::config::Config;
use visarm::joint::Joint;
use visarm::servo::{BusEvent, ServoMap, Synced};
use visarm::sim::render::Renderer;
use visarm::sim::world::World;
use visarm::tui::gauge::{GaugeShown, GaugeWatch};
use visarm::tui::live_detect::LiveDetector;
use visarm::tui::panels;
use visarm::tui::theme::Theme;
use visarm::tui::{Event, update};

/// Servo angles (channel order) the firmware reports with the arm at `q` and the config's
/// offsets.
fn servo_at(c: &Config, q: &[f64; 5]) -> [i32; 6] {
    let map = ServoMap::from_config(c);
    let mut servo = [0; 6];
    for (joint, deg) in Joint::ALL.iter().zip(q.iter().chain([&0.0])) {
        servo[usize::from(c.joints.get(*joint).channel)] =
            map.servo_from_joint(*joint, *deg).round() as i32;
    }
    servo
}

fn standing(pose: [i32; 6]) -> BusEvent {
    BusEvent::Connected {
        pose,
        angles: pose.map(f64::from),
        how: Synced::Booted,
    }
}

#[test]
fn the_joints_panel_shows_the_gauge_in_its_border() {
    let mut app = at_survey();
    let c = app.config.clone();
    let q = c.poses.survey_deg;
    let map = ServoMap::from_config(&c);
    let servo = Joint::ARM.map(|j| map.servo_from_joint(j, q[j.index()]).round());
    let mut truth = nominal_params(&c);
    truth.offset_deg[0] += 3.0;
    let board = nominal(&c).board_in_camera(&truth, &servo, &[0.0; 5]);
    let reading = Gauge::from_config(&c).read(&servo, &board);
    update(
        &mut app,
        Event::Gauge(GaugeShown {
            reading,
            source: "live",
            frame_ms: 12_000,
        }),
    );
    let mut t = Terminal::new(TestBackend::new(80, panels::joints::HEIGHT)).unwrap();
    t.draw(|f| panels::joints::render(f, f.area(), &app, &Theme::plain()))
        .unwrap();
    insta::assert_snapshot!(t.backend());
}

/// A frame of the simulated arm at the survey pose as commanded with `c`'s offsets.
fn frame_at_survey(c: &Config) -> visarm::camera::Frame {
    let s = sim(c);
    let world = World::generate(c, &s, 0, 5).unwrap();
    let state = settled(c, &s, &c.poses.survey_deg, 5);
    Renderer::new(c)
        .unwrap()
        .render(&world, &state, &s.render, 5)
}

/// What the live detector and the gauge make of a frame of the arm standing at the survey
/// pose (as the sort thread wires them).
fn read_live(c: &Config) -> GaugeShown {
    let mut live = LiveDetector::new(c).unwrap().expect("on by default");
    let mut gauge = GaugeWatch::new(c);
    let event = standing(servo_at(c, &c.poses.survey_deg));
    live.on_bus(&event, 0);
    gauge.on_bus(&event);
    let mut frame = frame_at_survey(c);
    frame.timestamp_ms = 1_000;
    let seen = live.on_frame(&frame).expect("due").unwrap();
    assert!(seen.pose_from_frame, "{seen:?}");
    let pose = live.take_board_pose().expect("registered in this frame");
    assert!(live.take_board_pose().is_none(), "once");
    gauge.read(&pose, "live", frame.timestamp_ms).unwrap()
}

#[test]
fn a_live_look_at_a_base_biased_arm_points_at_the_base_and_tuning_brings_it_to_zero() {
    let mut c = config();
    let s = c.sim.as_mut().unwrap();
    s.arm.bias_deg.base = 3.0;
    let before = read_live(&c);
    let best = before.reading.best().unwrap();
    assert_eq!(best.joint, Joint::Base, "{before:?}");
    assert!((best.offset_change_deg - 3.0).abs() < 0.4, "{before:?}");
    assert!(best.explained > 0.9, "{before:?}");

    // Tuned two thirds of the way: the arm re-moves with the new offset.
    c.joints.base.offset_deg = 2.0;
    let after = read_live(&c);
    let left = after.reading.best().unwrap();
    assert!(
        after.reading.rotation_deg < before.reading.rotation_deg / 2.0,
        "{before:?} -> {after:?}"
    );
    assert!(
        left.joint != Joint::Base || (left.offset_change_deg - 1.0).abs() < 0.4,
        "{after:?}"
    );
    c.joints.base.offset_deg = 3.0;
    let tuned = read_live(&c);
    assert!(tuned.reading.rotation_deg < 0.4, "{tuned:?}");
    assert!(tuned.reading.translation_mm < 3.0, "{tuned:?}");
}

/// The base's term in the gauge line (`base +3.0°`), deg.
fn base_lean(screen: &str) -> Option<f64> {
    let line = screen.lines().find(|l| l.contains("gauge ("))?;
    let rest = line.split("base ").nth(1)?;
    rest.split('°').next()?.trim().parse().ok()
}

#[test]
fn the_console_on_a_base_biased_simulator_shows_the_gauge_and_tuning_brings_it_down() {
    let pane = Pane::start_with_camera("0.5", "--sim-bias base=3");
    pane.wait_for("ready", crate::console_e2e::is_ready);
    pane.keys(&["S"]);
    let screen = pane.wait_for("a gauge pointing at the base", |s| {
        s.contains("gauge (live)") && base_lean(s).is_some_and(|d| (d - 3.0).abs() < 0.6)
    });
    assert!(
        screen.contains("→ base"),
        "the base explains most:\n{screen}"
    );
    // Tuning mode, base, two 1-degree steps up ([ ] pick the step; the first is 0.5).
    pane.keys(&["o", "1", "]", "Right", "Right"]);
    pane.wait_for("the gauge near zero", |s| {
        s.contains("+2.00*") && base_lean(s).is_some_and(|d| (d - 1.0).abs() < 0.6)
    });
}
