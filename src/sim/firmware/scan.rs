//! The firmware's `sscanf(line, "SET %d %d %d %d %d %d", ...)` on an AVR: `int` is 16 bits,
//! whitespace is skipped before each number, a sign must be followed by a digit, anything else
//! (a `.`, a letter) stops the parse. The result is the number of integers converted, or -1
//! (EOF) when the line ends before the first one.

/// Parses the numbers after the `SET` prefix of `line`: (count as sscanf returns it, values).
pub fn scan_set(line: &[u8]) -> (i32, [i32; 6]) {
    let mut values = [0i32; 6];
    // The literal "SET", already matched by the prefix rule.
    let mut rest = line.get(3..).unwrap_or_default();
    let mut count = 0i32;
    for slot in values.iter_mut() {
        let blanks = rest.iter().take_while(|&&b| is_c_space(b)).count();
        rest = rest.get(blanks..).unwrap_or_default();
        if rest.is_empty() {
            return (if count == 0 { -1 } else { count }, values);
        }
        let (negative, unsigned) = match rest.split_first() {
            Some((b'-', tail)) => (true, tail),
            Some((b'+', tail)) => (false, tail),
            _ => (false, rest),
        };
        let digits = unsigned.iter().take_while(|b| b.is_ascii_digit()).count();
        let Some((number, tail)) = unsigned.split_at_checked(digits).filter(|_| digits > 0) else {
            return (count, values);
        };
        let acc = number.iter().fold(0u32, |acc, d| {
            acc.wrapping_mul(10).wrapping_add(u32::from(d - b'0'))
        });
        let v = if negative { acc.wrapping_neg() } else { acc };
        *slot = i32::from(v as u16 as i16); // stored into a 16-bit int
        count += 1;
        rest = tail;
    }
    (count, values)
}

/// C's `isspace` in the "C" locale.
pub(super) fn is_c_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | 0x0b | 0x0c | b'\r')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_like_sscanf() {
        assert_eq!(scan_set(b"SET 10 0 0 0 0 0"), (6, [10, 0, 0, 0, 0, 0]));
        assert_eq!(scan_set(b"SET 1.5 2 3 4 5 6").0, 1);
        assert_eq!(scan_set(b"SET 0 0 0 0 0").0, 5);
        assert_eq!(scan_set(b"SET 10 0 0 0 0 0 0"), (6, [10, 0, 0, 0, 0, 0]));
        assert_eq!(
            scan_set(b"SET 200 -200 0 0 0 0"),
            (6, [200, -200, 0, 0, 0, 0])
        );
        assert_eq!(scan_set(b"SET10\t+3 -0 0 0 7x"), (6, [10, 3, 0, 0, 0, 7]));
        assert_eq!(scan_set(b"SETX 1 2 3 4 5 6").0, 0);
        assert_eq!(scan_set(b"SET - 1 2 3 4 5").0, 0);
        assert_eq!(scan_set(b"SET").0, -1);
        assert_eq!(scan_set(b"SET 1 2").0, 2);
    }

    #[test]
    fn sixteen_bit_int_wraps() {
        assert_eq!(
            scan_set(b"SET 70000 -32769 32767 0 0 0").1,
            [4464, 32767, 32767, 0, 0, 0]
        );
    }
}
