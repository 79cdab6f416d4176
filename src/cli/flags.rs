//! The one reader of command-line words that every subcommand uses.
//!
//! A flag is written with one dash or two, and with `-` or `_` inside
//! (`-shade_back`, `--shade-back`); [`normalize_flag`] maps every spelling
//! to one name. The course's flags are single-dash long words, which
//! argument crates do not take as they are, so this reader is our own. Its
//! messages name the flag in the course's spelling (`-size expects the
//! height, found the end of the command line`).

use crate::error::{Error, Result};
use std::path::PathBuf;

/// `-input`, `--input` and `--shade-back` all name `input`/`shade_back`.
pub fn normalize_flag(word: &str) -> Option<String> {
    let name = word.strip_prefix("--").or_else(|| word.strip_prefix('-'))?;
    if name.is_empty() || name.starts_with('-') {
        return None;
    }
    Some(name.replace('-', "_"))
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + (ca != cb) as usize).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The nearest known flag name, if it is near enough to be a typo.
pub fn suggest(name: &str, known: &[&str]) -> Option<String> {
    known
        .iter()
        .map(|k| (edit_distance(name, k), *k))
        .filter(|(d, k)| *d <= 2.max(k.len() / 3))
        .min()
        .map(|(_, k)| k.to_string())
}

/// `; did you mean -NAME?` for the nearest of `known`, or nothing.
pub fn did_you_mean(name: &str, known: &[&str]) -> String {
    suggest(name, known)
        .map(|s| format!("; did you mean -{s}?"))
        .unwrap_or_default()
}

/// Reads flags and their values, left to right.
pub struct FlagReader<'a> {
    words: &'a [String],
    pos: usize,
    /// The current flag in the course's spelling, for messages.
    flag: String,
}

impl<'a> FlagReader<'a> {
    pub fn new(words: &'a [String]) -> Self {
        FlagReader {
            words,
            pos: 0,
            flag: String::new(),
        }
    }

    /// The next word as written, and its flag name (`None` when the word is
    /// not a flag); `None` at the end.
    pub fn next_word(&mut self) -> Option<(&'a str, Option<String>)> {
        let word = self.words.get(self.pos)?;
        self.pos += 1;
        let name = normalize_flag(word);
        self.flag = name.as_ref().map_or_else(|| word.clone(), |n| format!("-{n}"));
        Some((word, name))
    }

    /// The next word, if it is `word`, taken.
    pub fn take_if(&mut self, word: &str) -> bool {
        let hit = self.words.get(self.pos).is_some_and(|w| w == word);
        self.pos += hit as usize;
        hit
    }

    /// The value after the current flag: a word that is not a flag, or a
    /// number (so `-depth -2 2 d.tga` takes `-2`).
    pub fn value(&mut self, what: &str) -> Result<&'a str> {
        match self.words.get(self.pos) {
            Some(w) if normalize_flag(w).is_none() || w.parse::<f64>().is_ok() => {
                self.pos += 1;
                Ok(w)
            }
            found => Err(Error::Usage(format!(
                "{} expects {what}, found {}",
                self.flag,
                found
                    .map(|w| format!("`{w}`"))
                    .unwrap_or_else(|| "the end of the command line".into())
            ))),
        }
    }

    pub fn path(&mut self, what: &str) -> Result<PathBuf> {
        Ok(PathBuf::from(self.value(what)?))
    }

    /// A finite number.
    pub fn float(&mut self, what: &str) -> Result<f32> {
        let w = self.value(what)?;
        match w.parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(Error::Usage(format!(
                "{} expects {what} (a number), found `{w}`",
                self.flag
            ))),
        }
    }

    /// `N` finite numbers, each named `what` in a message.
    pub fn floats<const N: usize>(&mut self, what: &str) -> Result<[f32; N]> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.float(what)?;
        }
        Ok(out)
    }

    /// A whole number in `min..=max`.
    pub fn uint(&mut self, what: &str, min: u32, max: u32) -> Result<u32> {
        let w = self.value(what)?;
        match w.parse::<i64>() {
            Ok(v) if v >= min as i64 && v <= max as i64 => Ok(v as u32),
            Ok(v) => Err(Error::Usage(format!(
                "{}: {what} must be between {min} and {max}, found {v}",
                self.flag
            ))),
            Err(_) => Err(Error::Usage(format!(
                "{} expects {what} (a whole number), found `{w}`",
                self.flag
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn every_spelling_names_one_flag() {
        for w in ["-shade_back", "--shade-back", "--shade_back", "-shade-back"] {
            assert_eq!(normalize_flag(w).as_deref(), Some("shade_back"), "{w}");
        }
        assert_eq!(normalize_flag("scene.txt"), None);
        assert_eq!(normalize_flag("---x"), None);
        assert_eq!(normalize_flag("-"), None);
    }

    #[test]
    fn values_and_their_messages() {
        let w = words("--size 20 x -depth -2 2.5 --grid");
        let mut r = FlagReader::new(&w);
        assert_eq!(r.next_word(), Some(("--size", Some("size".to_string()))));
        assert_eq!(r.uint("the width", 1, 100).unwrap(), 20);
        let e = r.uint("the height", 1, 100).unwrap_err().to_string();
        assert_eq!(e, "-size expects the height (a whole number), found `x`");
        assert_eq!(r.next_word().map(|(_, n)| n), Some(Some("depth".to_string())));
        assert_eq!(r.floats::<2>("t0 and t1").unwrap(), [-2.0, 2.5]);
        r.next_word();
        let e = r.value("nx").unwrap_err().to_string();
        assert_eq!(e, "-grid expects nx, found the end of the command line");
        assert_eq!(r.next_word(), None);
    }

    #[test]
    fn a_flag_is_not_a_value_but_a_number_is() {
        let w = words("-output -quiet");
        let mut r = FlagReader::new(&w);
        r.next_word();
        let e = r.path("an image file").unwrap_err().to_string();
        assert_eq!(e, "-output expects an image file, found `-quiet`");
    }

    #[test]
    fn typos_get_the_nearest_flag() {
        assert_eq!(suggest("shadow", &["shadows", "size"]).as_deref(), Some("shadows"));
        assert_eq!(suggest("zzzzzz", &["shadows", "size"]), None);
        assert_eq!(did_you_mean("inptu", &["input"]), "; did you mean -input?");
    }
}
