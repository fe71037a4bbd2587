//! Command-line values are parsed by clap into types: a bad value is refused with its flag
//! named and exit code 2, before the command starts (for `sim device`, before a pty exists).

use std::process::Command;

fn visarm(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_visarm"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn sim_device_refuses_a_bad_time_scale_and_unknown_faults() {
    for (args, reason) in [
        (&["--time-scale", "-1"][..], "'--time-scale <F>'"),
        (&["--time-scale", "nan"], "from 0.01 to 10"),
        (&["--time-scale", "inf"], "from 0.01 to 10"),
        (&["--time-scale", "1e308"], "from 0.01 to 10"),
        (&["--time-scale", "1e-300"], "give 0 (instant)"),
        (
            &["--faults", "silent,smoke"],
            "invalid value 'smoke' for '--faults <LIST>'",
        ),
    ] {
        let out = visarm(&[&["sim", "device", "--pty"][..], args].concat());
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(out.stdout.is_empty(), "no pty path was printed: {args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(reason), "{args:?}: {err}");
    }
}

#[test]
fn fault_names_on_the_command_line_are_the_documented_ones() {
    use clap::ValueEnum;
    use visarm::sim::firmware::Fault;
    for fault in Fault::ALL {
        let value = fault.to_possible_value().unwrap();
        assert_eq!(value.get_name(), fault.name());
    }
}
