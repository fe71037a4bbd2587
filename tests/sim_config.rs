//! Every `[sim]` refusal: one case file per refusal under tests/configs/invalid/sim_*.toml, each
//! the shipped config with one value changed, refused with the key, the allowed range and the
//! line of the offending value.

use std::path::Path;
use toml_edit::{DocumentMut, Item};
use visarm::config::Config;

const SHIPPED: &str = "config/visarm.toml";

fn check(case: &str) {
    let case_path = format!("tests/configs/invalid/{case}.toml");
    let case_doc: DocumentMut = std::fs::read_to_string(&case_path)
        .unwrap()
        .parse()
        .unwrap();
    let key = case_doc["key"].as_str().unwrap().to_string();
    let expect = case_doc["expect"].as_str().unwrap().to_string();
    let mut doc: DocumentMut = std::fs::read_to_string(SHIPPED).unwrap().parse().unwrap();
    let mut item: &mut Item = doc.as_item_mut();
    for segment in key.split('.') {
        item = &mut item[segment];
    }
    assert!(
        !item.is_none(),
        "{case}: {key} is not in the shipped config"
    );
    let decor = item.as_value().unwrap().decor().clone();
    *item = case_doc["value"].clone();
    *item.as_value_mut().unwrap().decor_mut() = decor;
    let source = doc.to_string();
    let err = Config::parse(&source, Path::new("bad.toml"))
        .expect_err(&format!("{case} must be refused"));
    let issue = err
        .issues
        .iter()
        .find(|i| format!("{}: {}", i.key, i.message) == expect)
        .unwrap_or_else(|| panic!("{case}: expected `{expect}`, got:\n{err}"));
    let line = issue.position.expect("located").line;
    let text = source.lines().nth(line - 1).unwrap();
    let leaf = key.rsplit('.').next().unwrap();
    assert!(
        text.contains(leaf),
        "{case}: line {line} `{text}` does not show {leaf}"
    );
}

macro_rules! refusal {
    ($name:ident) => {
        #[test]
        fn $name() {
            check(stringify!($name));
        }
    };
}

refusal!(sim_cube_count);
refusal!(sim_cube_size);
refusal!(sim_cube_mass);
refusal!(sim_cube_gap);
refusal!(sim_bin_radius);
refusal!(sim_bias);
refusal!(sim_compliance);
refusal!(sim_camera_mass);
refusal!(sim_backlash);
refusal!(sim_deadband);
refusal!(sim_joint_noise);
refusal!(sim_servo_speed);
refusal!(sim_open_gap_range);
refusal!(sim_open_gap_narrow);
refusal!(sim_pad_depth);
refusal!(sim_finger_length);
refusal!(sim_finger_width);
refusal!(sim_finger_thickness);
refusal!(sim_across_tol);
refusal!(sim_along_tol);
refusal!(sim_height_tol);
refusal!(sim_yaw_tol);
refusal!(sim_miss_push);
refusal!(sim_light_level);
refusal!(sim_light_not_finite);
refusal!(sim_color_temperature);
refusal!(sim_light_azimuth);
refusal!(sim_light_elevation);
refusal!(sim_pixel_noise);
refusal!(sim_blur_passes);
refusal!(sim_color_jitter);
refusal!(sim_paper_margin);

#[test]
fn every_sim_case_file_has_a_test() {
    let listed = include_str!("sim_config.rs");
    for entry in std::fs::read_dir("tests/configs/invalid").unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if let Some(stem) = name
            .strip_prefix("sim_")
            .and_then(|n| n.strip_suffix(".toml"))
        {
            assert!(
                listed.contains(&format!("refusal!(sim_{stem});")),
                "{name} has no refusal! line"
            );
        }
    }
}

#[test]
fn the_shipped_sim_section_is_accepted_and_a_config_without_it_too() {
    let source = std::fs::read_to_string(SHIPPED).unwrap();
    assert!(
        Config::parse(&source, Path::new(SHIPPED))
            .unwrap()
            .sim
            .is_some()
    );
    let mut doc: DocumentMut = source.parse().unwrap();
    doc.remove("sim");
    assert!(
        Config::parse(&doc.to_string(), Path::new("rig.toml"))
            .unwrap()
            .sim
            .is_none()
    );
}
