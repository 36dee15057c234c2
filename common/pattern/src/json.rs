//! JSON output in the form the original writes (`json.dump(indent=2)`): key order kept, integers kept,
//! floats as Python `repr` (shortest round-trip, `1e-05`, `-0.0`), plus helpers that keep untouched numbers.

use serde_json::ser::{Formatter, PrettyFormatter};
use serde_json::{Map, Number, Value};
use std::io;

/// Python `repr(float)` of a finite `x`: the shortest digits that round-trip, in fixed notation when the
/// decimal exponent is in -4..16, else scientific with a signed exponent of at least two digits.
pub fn py_float_repr(x: f64) -> String {
    let mut out = Vec::with_capacity(24);
    write_py_float(&mut out, x);
    String::from_utf8(out).expect("ASCII")
}

/// A fixed buffer for the digits of `{:e}` (at most 17 digits, a point, `e-324`): formatting into it needs
/// no allocation, and the spec writer formats every coordinate.
struct Digits {
    buf: [u8; 40],
    len: usize,
}

impl std::fmt::Write for Digits {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let end = self.len + s.len();
        self.buf.get_mut(self.len..end).ok_or(std::fmt::Error)?.copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

/// Append [`py_float_repr`] of `x` to `out`.
pub fn write_py_float(out: &mut Vec<u8>, x: f64) {
    if !x.is_finite() {
        // Python writes these as bare words; the loader rejects them, so they only appear if a caller asks.
        let word: &[u8] = if x.is_nan() {
            b"NaN"
        } else if x > 0.0 {
            b"Infinity"
        } else {
            b"-Infinity"
        };
        out.extend_from_slice(word);
        return;
    }
    let mut sci = Digits { buf: [0; 40], len: 0 };
    // Shortest round-trip digits: "d.ddde[-]x".
    std::fmt::Write::write_fmt(&mut sci, format_args!("{:e}", x.abs())).expect("a float's digits fit in 40 bytes");
    let sci = &sci.buf[..sci.len];
    let e_at = sci.iter().position(|&c| c == b'e').expect("LowerExp always has an exponent");
    let exp: i32 =
        std::str::from_utf8(&sci[e_at + 1..]).ok().and_then(|e| e.parse().ok()).expect("an integer exponent");
    let mut digits = [0u8; 24];
    let mut n = 0;
    for &c in sci[..e_at].iter().filter(|&&c| c != b'.') {
        digits[n] = c;
        n += 1;
    }
    let digits = &digits[..n];
    if x.is_sign_negative() {
        out.push(b'-');
    }
    if (-4..16).contains(&exp) {
        if exp >= 0 {
            let int_len = (exp + 1) as usize;
            if digits.len() <= int_len {
                out.extend_from_slice(digits);
                out.resize(out.len() + int_len - digits.len(), b'0');
                out.extend_from_slice(b".0");
            } else {
                out.extend_from_slice(&digits[..int_len]);
                out.push(b'.');
                out.extend_from_slice(&digits[int_len..]);
            }
        } else {
            out.extend_from_slice(b"0.");
            out.resize(out.len() + (-exp - 1) as usize, b'0');
            out.extend_from_slice(digits);
        }
    } else {
        out.push(digits[0]);
        if digits.len() > 1 {
            out.push(b'.');
            out.extend_from_slice(&digits[1..]);
        }
        out.extend_from_slice(format!("e{}{:02}", if exp < 0 { '-' } else { '+' }, exp.abs()).as_bytes());
    }
}

/// serde_json formatter: two-space pretty printing with Python float spelling.
struct PyFormatter<'a>(PrettyFormatter<'a>);

macro_rules! delegate {
    ($($name:ident($($arg:ident: $ty:ty),*)),* $(,)?) => {
        $(
            #[inline]
            fn $name<W: ?Sized + io::Write>(&mut self, w: &mut W $(, $arg: $ty)*) -> io::Result<()> {
                self.0.$name(w $(, $arg)*)
            }
        )*
    };
}

impl Formatter for PyFormatter<'_> {
    delegate!(
        begin_array(),
        end_array(),
        begin_array_value(first: bool),
        end_array_value(),
        begin_object(),
        end_object(),
        begin_object_key(first: bool),
        begin_object_value(),
        end_object_value(),
    );

    fn write_f64<W: ?Sized + io::Write>(&mut self, w: &mut W, value: f64) -> io::Result<()> {
        let mut buf = Vec::with_capacity(24);
        write_py_float(&mut buf, value);
        w.write_all(&buf)
    }
}

/// Serialise with indent 2 and Python float spelling; a trailing newline is not added.
pub fn to_pretty_string(value: &Value) -> String {
    let mut out = Vec::with_capacity(16 * 1024);
    let mut ser = serde_json::Serializer::with_formatter(&mut out, PyFormatter(PrettyFormatter::with_indent(b"  ")));
    serde::Serialize::serialize(value, &mut ser).expect("serialising a Value into memory cannot fail");
    String::from_utf8(out).expect("serde_json writes UTF-8")
}

/// A JSON number for `new`, reusing `old` when it already holds exactly that value (so an integer that was
/// an integer stays one, and `-0.0` stays `-0.0`).
pub fn num(old: Option<&Value>, new: f64) -> Value {
    if let Some(Value::Number(n)) = old {
        if let Some(o) = n.as_f64() {
            if o == new && o.is_sign_negative() == new.is_sign_negative() {
                return Value::Number(n.clone());
            }
        }
    }
    Number::from_f64(new).map(Value::Number).unwrap_or(Value::Null)
}

/// A JSON array of numbers, reusing the elements of `old` that are unchanged.
pub fn num_array(old: Option<&Value>, new: &[f64]) -> Value {
    let olds = old.and_then(Value::as_array);
    Value::Array(new.iter().enumerate().map(|(i, &x)| num(olds.and_then(|a| a.get(i)), x)).collect())
}

/// Set `key` in `map` (keeping its position if present, appending otherwise).
pub fn set(map: &mut Map<String, Value>, key: &str, value: Value) {
    if let Some(slot) = map.get_mut(key) {
        *slot = value;
    } else {
        map.insert(key.to_owned(), value);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_repr_cases() {
        let cases = [
            (0.0, "0.0"),
            (-0.0, "-0.0"),
            (1.0, "1.0"),
            (0.1, "0.1"),
            (1e-5, "1e-05"),
            (0.0001, "0.0001"),
            (1e16, "1e+16"),
            (1e15, "1000000000000000.0"),
            (123.456, "123.456"),
            (-2.5e-7, "-2.5e-07"),
            (1.5e300, "1.5e+300"),
            (29.999999999999993, "29.999999999999993"),
            (0.17666666666666667, "0.17666666666666667"),
        ];
        for (x, want) in cases {
            assert_eq!(py_float_repr(x), want, "{x:e}");
        }
    }

    #[test]
    fn keeps_ints_and_order() {
        let v: Value = serde_json::from_str(r#"{"b": 1, "a": [-0.0, 2, 1e-05]}"#).unwrap();
        assert_eq!(to_pretty_string(&v), "{\n  \"b\": 1,\n  \"a\": [\n    -0.0,\n    2,\n    1e-05\n  ]\n}");
        assert_eq!(num(v.get("b"), 1.0), Value::from(1));
        assert_eq!(num(v.get("b"), 1.5), Value::from(1.5));
    }
}
