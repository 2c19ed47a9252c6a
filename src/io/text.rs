//! Byte-slice lexing shared by the text readers (no per-line `String` allocation).

use super::error::{IoError, snippet};

/// Lines of a byte buffer, numbered from 1, without their terminator.
///
/// `\n`, `\r\n` and a lone `\r` all end a line.
pub(crate) struct Lines<'a> {
    rest: &'a [u8],
    line: usize,
}

impl<'a> Lines<'a> {
    /// Lines of `bytes`.
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Self {
            rest: bytes,
            line: 0,
        }
    }

    /// The bytes not yet returned.
    pub(crate) fn rest(&self) -> &'a [u8] {
        self.rest
    }

    /// Number of the last line returned (0 before the first).
    pub(crate) fn line(&self) -> usize {
        self.line
    }
}

impl<'a> Iterator for Lines<'a> {
    type Item = (usize, &'a [u8]);

    fn next(&mut self) -> Option<Self::Item> {
        if self.rest.is_empty() {
            return None;
        }
        self.line += 1;
        let rest = self.rest;
        match rest.iter().position(|&b| b == b'\n' || b == b'\r') {
            Some(i) => {
                let (line, tail) = rest.split_at(i);
                let skip = if tail.starts_with(b"\r\n") { 2 } else { 1 };
                self.rest = tail.get(skip..).unwrap_or_default();
                Some((self.line, line))
            }
            None => {
                self.rest = &[];
                Some((self.line, rest))
            }
        }
    }
}

/// Whitespace-separated tokens of one line.
pub(crate) fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
}

/// `line` up to (not including) the first `#`.
pub(crate) fn strip_comment(line: &[u8]) -> &[u8] {
    match line.iter().position(|&b| b == b'#') {
        Some(i) => line.split_at(i).0,
        None => line,
    }
}

/// True when `bytes` is empty or only whitespace.
pub(crate) fn is_blank(bytes: &[u8]) -> bool {
    bytes.iter().all(u8::is_ascii_whitespace)
}

/// Parse a float token (`inf`, `nan` accepted, as Rust's parser does).
pub(crate) fn parse_f64(token: &[u8]) -> Option<f64> {
    std::str::from_utf8(token).ok()?.parse::<f64>().ok()
}

/// Parse an `f32` token (rounded once, directly from the decimal text).
pub(crate) fn parse_f32(token: &[u8]) -> Option<f32> {
    std::str::from_utf8(token).ok()?.parse::<f32>().ok()
}

/// Parse a float token or report it with its line.
pub(crate) fn f64_at(token: &[u8], line: usize) -> Result<f64, IoError> {
    parse_f64(token).ok_or_else(|| IoError::BadNumber {
        line,
        token: snippet(token),
    })
}

/// Parse a decimal integer with optional sign; `None` on anything else or overflow.
pub(crate) fn parse_i64(token: &[u8]) -> Option<i64> {
    let (neg, digits) = match token.split_first() {
        Some((b'-', d)) => (true, d),
        Some((b'+', d)) => (false, d),
        _ => (false, token),
    };
    if digits.is_empty() {
        return None;
    }
    let mut v: i64 = 0;
    for &b in digits {
        if !b.is_ascii_digit() {
            return None;
        }
        v = v.checked_mul(10)?.checked_add(i64::from(b - b'0'))?;
    }
    Some(if neg { -v } else { v })
}

/// Parse a non-negative integer count token or report it with its line.
pub(crate) fn count_at(token: &[u8], line: usize) -> Result<u64, IoError> {
    parse_i64(token)
        .and_then(|v| u64::try_from(v).ok())
        .ok_or_else(|| IoError::BadNumber {
            line,
            token: snippet(token),
        })
}

/// A whitespace token stream over a whole buffer that tracks line numbers.
pub(crate) struct TokenStream<'a> {
    data: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> TokenStream<'a> {
    /// Tokens of `data`, whose first byte is on line `first_line`.
    pub(crate) fn new(data: &'a [u8], first_line: usize) -> Self {
        Self {
            data,
            pos: 0,
            line: first_line,
        }
    }

    /// Line of the next unread byte.
    pub(crate) fn line(&self) -> usize {
        self.line
    }

    /// Bytes not yet consumed.
    pub(crate) fn remaining(&self) -> usize {
        self.data.len().saturating_sub(self.pos)
    }

    fn skip_ws(&mut self) {
        while let Some(&b) = self.data.get(self.pos) {
            if b == b'\n' {
                self.line += 1;
            } else if b == b'\r' {
                if self.data.get(self.pos + 1) != Some(&b'\n') {
                    self.line += 1;
                }
            } else if !b.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
    }

    /// The next token and the line it is on.
    pub(crate) fn next_token(&mut self) -> Option<(&'a [u8], usize)> {
        self.skip_ws();
        let start = self.pos;
        while let Some(&b) = self.data.get(self.pos) {
            if b.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
        }
        let tok = self.data.get(start..self.pos)?;
        if tok.is_empty() {
            None
        } else {
            Some((tok, self.line))
        }
    }

    /// Skip everything up to and including the end of the current line.
    pub(crate) fn skip_line(&mut self) {
        while let Some(&b) = self.data.get(self.pos) {
            self.pos += 1;
            if b == b'\n' {
                self.line += 1;
                return;
            }
            if b == b'\r' {
                if self.data.get(self.pos) == Some(&b'\n') {
                    self.pos += 1;
                }
                self.line += 1;
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_handle_all_terminators() {
        let v: Vec<_> = Lines::new(b"a\nb\r\nc\rd").collect();
        assert_eq!(
            v,
            vec![
                (1, &b"a"[..]),
                (2, &b"b"[..]),
                (3, &b"c"[..]),
                (4, &b"d"[..])
            ]
        );
        assert_eq!(Lines::new(b"a\n\n").count(), 2);
    }

    #[test]
    fn numbers() {
        assert_eq!(parse_f64(b"1.5e3"), Some(1500.0));
        assert!(parse_f64(b"nan").is_some_and(f64::is_nan));
        assert!(parse_f64(b"-inf").is_some_and(f64::is_infinite));
        assert!(parse_f64(b"1.2.3").is_none());
        assert_eq!(parse_i64(b"-17"), Some(-17));
        assert_eq!(parse_i64(b"99999999999999999999"), None);
        assert_eq!(parse_i64(b"-"), None);
    }

    #[test]
    fn token_stream_counts_lines() {
        let mut t = TokenStream::new(b"a b\r\n c\n\nd", 1);
        assert_eq!(t.next_token(), Some((&b"a"[..], 1)));
        t.skip_line();
        assert_eq!(t.next_token(), Some((&b"c"[..], 2)));
        assert_eq!(t.next_token(), Some((&b"d"[..], 4)));
        assert_eq!(t.next_token(), None);
    }
}
