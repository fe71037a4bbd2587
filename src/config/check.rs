//! The one checker every section's validation reports through: a problem is a key path and
//! what is wrong with its value, and the common checks (finite, within a range, positive, a
//! count, a sign, an increasing pair, an odd kernel size) word their messages alike.

use crate::number_text::number;

/// One thing wrong with a config, before it is located in the source.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub path: String,
    pub message: String,
}

#[derive(Default)]
pub(super) struct Checker {
    problems: Vec<Problem>,
}

impl Checker {
    pub(super) fn fail(&mut self, path: impl Into<String>, message: impl Into<String>) {
        self.problems.push(Problem {
            path: path.into(),
            message: message.into(),
        });
    }

    pub(super) fn finite(&mut self, path: &str, value: f64) -> bool {
        if value.is_finite() {
            true
        } else {
            self.fail(path, format!("{value} is not a finite number"));
            false
        }
    }

    pub(super) fn within(&mut self, path: &str, value: f64, lo: f64, hi: f64, unit: &str) {
        if self.finite(path, value) && !(lo..=hi).contains(&value) {
            self.fail(
                path,
                format!(
                    "{} is outside the allowed range {lo}..{hi} {unit}",
                    number(value)
                ),
            );
        }
    }

    pub(super) fn positive(&mut self, path: &str, value: f64, unit: &str) {
        if self.finite(path, value) && value <= 0.0 {
            self.fail(
                path,
                format!("{} must be greater than 0 {unit}", number(value)),
            );
        }
    }

    pub(super) fn non_negative(&mut self, path: &str, value: f64, unit: &str) {
        if self.finite(path, value) && value < 0.0 {
            self.fail(
                path,
                format!("{} must not be negative (a length, {unit})", number(value)),
            );
        }
    }

    /// An integer setting that sizes memory or time: bounded above as well as below.
    pub(super) fn count(
        &mut self,
        path: &str,
        value: impl Into<u64>,
        lo: u64,
        hi: u64,
        unit: &str,
    ) {
        let value = value.into();
        if !(lo..=hi).contains(&value) {
            self.fail(
                path,
                format!("{value} is outside the allowed range {lo}..{hi} {unit}"),
            );
        }
    }

    pub(super) fn sign(&mut self, path: &str, value: i8) {
        if value != 1 && value != -1 {
            self.fail(path, format!("{value} is not allowed: use 1 or -1"));
        }
    }

    /// A `[low, high]` pair: each within `lo..hi`, and increasing.
    pub(super) fn range(&mut self, path: &str, r: [f64; 2], lo: f64, hi: f64, unit: &str) {
        self.within(&format!("{path}[0]"), r[0], lo, hi, unit);
        self.within(&format!("{path}[1]"), r[1], lo, hi, unit);
        if r[0].is_finite() && r[1].is_finite() && r[0] >= r[1] {
            self.fail(
                path,
                format!("[{}, {}] must be increasing (low, high)", r[0], r[1]),
            );
        }
    }

    /// A kernel size: odd, within `lo..hi` px.
    pub(super) fn odd(&mut self, path: &str, v: u32, lo: u32, hi: u32) {
        if v.is_multiple_of(2) || !(lo..=hi).contains(&v) {
            self.fail(
                path,
                format!("{v} must be an odd number in {lo}..{hi} px (a kernel size)"),
            );
        }
    }

    /// The problems of another section, in their order.
    pub(super) fn extend(&mut self, problems: Vec<Problem>) {
        self.problems.extend(problems);
    }

    pub(super) fn into_problems(self) -> Vec<Problem> {
        self.problems
    }
}
