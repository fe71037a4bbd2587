//! The `[sim]` section is optional: a real rig's config (`backend = "serial"`) may leave it
//! out; `backend = "sim"` without it is refused (tests/configs/invalid/sim_backend_without_sim.toml). Its refusals are case
//! files under tests/configs/invalid/sim_*.toml, checked by tests/config_invalid.rs.

use std::path::Path;
use toml_edit::DocumentMut;
use visarm::config::Config;

const SHIPPED: &str = "config/visarm.toml";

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
    doc["backend"] = toml_edit::value("serial");
    assert!(
        Config::parse(&doc.to_string(), Path::new("rig.toml"))
            .unwrap()
            .sim
            .is_none()
    );
}
