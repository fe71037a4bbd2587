//! The firmware's `sscanf(line, "SET %d %d %d %d %d %d", ...)` on an AVR: `int` is 16 bits,
//! whitespace is skipped before each number, a sign must be followed by a digit, anything else
//! (a `.`, a letter) stops the parse. The result is the number of integers converted, or -1
//! (EOF) when the line ends before the first one.

/// Parses the numbers after the `SET` prefix of `line`: (count as sscanf returns it, values).
pub fn scan_set(line: &[u8]) -> (i32, [i32; 6]) {
    let mut values = [0i32; 6];
    let mut pos = line.len().min(3); // the literal "SET", already matched by the prefix rule
    let mut count = 0i32;
    for slot in values.iter_mut() {
        while pos < line.len() && is_c_space(line[pos]) {
            pos += 1;
        }
        if pos >= line.len() {
            return (if count == 0 { -1 } else { count }, values);
        }
        let negative = match line[pos] {
            b'-' => {
                pos += 1;
                true
            }
            b'+' => {
                pos += 1;
                false
            }
            _ => false,
        };
        let start = pos;
        let mut acc: u32 = 0;
        while pos < line.len() && line[pos].is_ascii_digit() {
            acc = acc
                .wrapping_mul(10)
                .wrapping_add(u32::from(line[pos] - b'0'));
            pos += 1;
        }
        if pos == start {
            return (count, values);
        }
        let v = if negative { acc.wrapping_neg() } else { acc };
        *slot = i32::from(v as u16 as i16); // stored into a 16-bit int
        count += 1;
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
