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

/// `text` with every run of digits too long to read (a parser's or a check's echo of
/// `1e308` as 309 digits) in the form [`number`] gives it; the rest as it was.
pub fn short_numbers(text: &str) -> String {
    /// Shorter runs are left as typed: f64's longest exact form has 17 significant digits.
    const LONG: usize = 24;
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        let (before, from) = rest.split_at(start);
        out.push_str(before);
        let end = numeral_end(from);
        let (numeral, after) = from.split_at(end);
        match numeral.parse::<f64>() {
            Ok(v) if numeral.len() > LONG => out.push_str(&number(v)),
            _ => out.push_str(numeral),
        }
        rest = after;
    }
    out.push_str(rest);
    out
}

/// The length of the digits (with one decimal point between digits) `text` starts with.
fn numeral_end(text: &str) -> usize {
    let bytes = text.as_bytes();
    let digits = |from: usize| {
        bytes
            .get(from..)
            .unwrap_or_default()
            .iter()
            .take_while(|b| b.is_ascii_digit())
            .count()
    };
    let whole = digits(0);
    if bytes.get(whole) == Some(&b'.') {
        let fraction = digits(whole + 1);
        if fraction > 0 {
            return whole + 1 + fraction;
        }
    }
    whole
}

#[cfg(test)]
mod tests {
    use super::{fixed, number, short_numbers};

    #[test]
    fn long_runs_of_digits_in_a_message_are_made_short() {
        let huge = format!("{}", 1e308_f64);
        let tiny = format!("{}", 1e-300_f64);
        assert_eq!(
            short_numbers(&format!("floating point `{huge}`, expected u8")),
            "floating point `1e308`, expected u8"
        );
        assert_eq!(
            short_numbers(&format!(
                "0 is outside the allowed range -{huge}..{tiny} deg"
            )),
            "0 is outside the allowed range -1e308..1e-300 deg"
        );
        assert_eq!(
            short_numbers("line 12: 95.5 is outside 0..90 (0.30000000000000004)"),
            "line 12: 95.5 is outside 0..90 (0.30000000000000004)"
        );
        assert_eq!(short_numbers("no digits"), "no digits");
        assert_eq!(short_numbers("ends with 7."), "ends with 7.");
    }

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
