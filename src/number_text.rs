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

#[cfg(test)]
mod tests {
    use super::number;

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
