//! How numbers are written in tables, messages and labels.

/// A number with 3 significant digits (scientific outside 1e-3 .. 1e5).
pub fn sig3(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-3..5).contains(&mag) {
        return format!("{v:.2e}");
    }
    let decimals = (2 - mag).max(0) as usize;
    format!("{v:.decimals$}")
}

/// [`sig3`], with infinities as `∞` / `−∞` (the notation of every table and figure) and NaN (no
/// value) as `–`.
pub fn bound(v: f64) -> String {
    if v.is_infinite() {
        if v > 0.0 { "∞".into() } else { "−∞".into() }
    } else if v.is_nan() {
        "–".into()
    } else {
        sig3(v)
    }
}

/// [`sig3`] of a finite number, `–` otherwise.
pub fn finite(v: f64) -> String {
    if v.is_finite() { sig3(v) } else { "–".into() }
}

/// The table border for standard output: box drawing on a terminal, plain ASCII when it goes to
/// a file, a pipe or a CI log (which may not be UTF-8 or may not use a monospaced font).
pub fn terminal_table_preset() -> comfy_table::TableStyle {
    use std::io::IsTerminal;
    if std::io::stdout().is_terminal() {
        comfy_table::presets::UTF8_FULL_CONDENSED
    } else {
        comfy_table::presets::ASCII_FULL_CONDENSED
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_significant_digits() {
        assert_eq!(sig3(0.29954), "0.300");
        assert_eq!(sig3(2.504), "2.50");
        assert_eq!(sig3(123.4), "123");
        assert_eq!(sig3(4.8828125e-4), "4.88e-4");
        assert_eq!(bound(f64::INFINITY), "∞");
        assert_eq!(finite(f64::NAN), "–");
    }
}
