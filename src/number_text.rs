//! Numbers in messages: as typed when short, in exponent form when huge or tiny, so that a
//! refused `1e308` reads `1e308`, not 309 digits.

/// `95`, `0.05`, `1e308`, `-2.5e-7`, `NaN`, `inf`.
pub fn number(value: f64) -> String {
    let size = value.abs();
    if value.is_finite() && value != 0.0 && !(1e-4..1e9).contains(&size) {
        format!("{value:e}")
    } else {
        format!("{value}")
    }
}

/// `value` with `decimals` places, as `{:.N}` gives it, but in exponent form past 1e9 (a
/// target of 1e308 mm reads `1e308`, not 309 digits and two decimals).
pub fn fixed(value: f64, decimals: usize) -> String {
    if value.is_finite() && value.abs() >= 1e9 {
        format!("{value:e}")
    } else {
        format!("{value:.decimals$}")
    }
}

#[cfg(test)]
mod tests {
    use super::{fixed, number};

    #[test]
    fn fixed_keeps_its_places_until_the_number_is_huge() {
        assert_eq!(fixed(12.345, 1), "12.3");
        assert_eq!(fixed(-0.5, 2), "-0.50");
        assert_eq!(fixed(1e308, 2), "1e308");
        assert_eq!(fixed(-2.5e12, 1), "-2.5e12");
        assert_eq!(fixed(f64::NAN, 1), "NaN");
    }

    #[test]
    fn huge_and_tiny_numbers_are_short() {
        assert_eq!(number(1e308), "1e308");
        assert_eq!(number(-2.5e-7), "-2.5e-7");
        assert_eq!(number(95.0), "95");
        assert_eq!(number(0.05), "0.05");
        assert_eq!(number(0.0), "0");
        assert_eq!(number(123_456_789.0), "123456789");
        assert_eq!(number(f64::NAN), "NaN");
    }
}
