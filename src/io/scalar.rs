//! Plain text column of numbers: one value per line, `#` comments and blank lines allowed.

use super::error::IoError;
use super::text::{Lines, f64_at, is_blank, strip_comment, tokens};

/// Parse a column of numbers (one per line; `#` starts a comment; blank lines are skipped).
///
/// `nan`/`inf` are accepted (validation decides); a line with more than one value is an error.
pub fn read_scalar_column(bytes: &[u8]) -> Result<Vec<f64>, IoError> {
    if is_blank(bytes) {
        return Err(IoError::Empty);
    }
    let mut values = Vec::new();
    for (line, raw) in Lines::new(bytes) {
        let mut toks = tokens(strip_comment(raw));
        let Some(tok) = toks.next() else { continue };
        if toks.next().is_some() {
            return Err(IoError::Syntax {
                line,
                message: "expected one value per line".into(),
            });
        }
        values.push(f64_at(tok, line)?);
    }
    if values.is_empty() {
        return Err(IoError::Empty);
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column() {
        assert_eq!(
            read_scalar_column(b"# f\n1\n\n 2.5 # two\r\n-3e1").unwrap(),
            vec![1.0, 2.5, -30.0]
        );
        assert_eq!(
            read_scalar_column(b"1\n2 3\n").unwrap_err().to_string(),
            "line 2: expected one value per line"
        );
        assert_eq!(
            read_scalar_column(b"1\nabc\n").unwrap_err().to_string(),
            "line 2: cannot parse number \"abc\""
        );
        assert!(matches!(
            read_scalar_column(b"# only\n"),
            Err(IoError::Empty)
        ));
    }
}
