//! Splits scene text into whitespace-separated tokens that remember where
//! they came from.
//!
//! The course reads its files with `scanf("%s")`, so a token is any run of
//! non-whitespace bytes: braces must stand apart (`Group{` is one token), and
//! there is no comment syntax.

use crate::error::{Error, Location, Result};
use std::path::Path;

/// The bytes of a text input file as text: UTF-8 without NUL bytes. A file
/// that is not text (a binary, a picture given by mistake) is an error at
/// the line and column of its first offending byte.
pub fn text_of<'a>(bytes: &'a [u8], path: &Path) -> Result<&'a str> {
    let (valid, found) = match std::str::from_utf8(bytes) {
        // `contains` on bytes is the vectorised memchr; finding a `char`
        // would step through the text one byte at a time.
        Ok(text) if !bytes.contains(&0) => return Ok(text),
        Ok(_) => (
            bytes.iter().position(|&b| b == 0).unwrap_or_default(),
            "a NUL byte".to_string(),
        ),
        Err(e) => (
            e.valid_up_to(),
            format!("the byte 0x{:02x}, which is not UTF-8", bytes[e.valid_up_to()]),
        ),
    };
    // Everything before the bad byte is valid text: count lines and
    // characters there.
    let before = std::str::from_utf8(&bytes[..valid]).unwrap_or_default();
    let line = before.matches('\n').count() as u32 + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) as u32 + 1;
    Err(Error::Parse {
        location: Location {
            file: path.to_path_buf(),
            line,
            column,
        },
        message: format!("expected text, found {found}"),
    })
}

/// One word of the input with its 1-based line and column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Token<'a> {
    pub text: &'a str,
    pub line: u32,
    pub column: u32,
}

/// Tokenises the whole input; the result also records where the text ends so
/// that "unexpected end of file" errors can point there.
pub fn tokenize(text: &str) -> (Vec<Token<'_>>, (u32, u32)) {
    let mut tokens = Vec::new();
    let mut line = 1u32;
    let mut column = 1u32;
    let mut start: Option<(usize, u32, u32)> = None;
    for (i, ch) in text.char_indices() {
        if ch.is_whitespace() {
            if let Some((s, l, c)) = start.take() {
                tokens.push(Token {
                    text: &text[s..i],
                    line: l,
                    column: c,
                });
            }
            if ch == '\n' {
                line += 1;
                column = 1;
            } else {
                column += 1;
            }
        } else {
            if start.is_none() {
                start = Some((i, line, column));
            }
            column += ch.len_utf8() as u32;
        }
    }
    if let Some((s, l, c)) = start {
        tokens.push(Token {
            text: &text[s..],
            line: l,
            column: c,
        });
    }
    (tokens, (line, column))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_carry_line_and_column() {
        let (toks, end) = tokenize("Group {\n\tnumObjects 1\n}");
        let words: Vec<_> = toks.iter().map(|t| (t.text, t.line, t.column)).collect();
        assert_eq!(
            words,
            vec![
                ("Group", 1, 1),
                ("{", 1, 7),
                ("numObjects", 2, 2),
                ("1", 2, 13),
                ("}", 3, 1)
            ]
        );
        assert_eq!(end, (3, 2));
    }

    #[test]
    fn braces_glued_to_words_stay_one_token() {
        let (toks, _) = tokenize("Background{ }");
        assert_eq!(toks[0].text, "Background{");
    }
}
