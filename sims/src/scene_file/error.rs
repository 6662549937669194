//! Why a scene file is refused: one error naming the file, the line and column, and the key, so
//! a user's typo is one line to fix rather than a panic or a silently different task.

use std::fmt;

/// A scene file that cannot be loaded: where (file, 1-based line and column, the key or table
/// at fault) and what is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SceneFileError {
    /// The file as the caller named it (`<builtin>/NAME.toml` for a built-in task).
    pub file: String,
    /// 1-based line of the offending value (0 when the error has no place in the file).
    pub line: usize,
    /// 1-based column of the offending value (0 when unknown).
    pub column: usize,
    /// The key (dotted path such as `bodies.green.mass`) at fault; empty when the parser could
    /// not tell.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for SceneFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if self.line > 0 {
            write!(f, ":{}:{}", self.line, self.column)?;
        }
        if !self.key.is_empty() {
            write!(f, ": `{}`", self.key)?;
        }
        // toml's messages can span lines; the CLI prints one.
        let message = self.message.split_whitespace().collect::<Vec<_>>().join(" ");
        write!(f, ": {message}")
    }
}

impl std::error::Error for SceneFileError {}

/// Turns byte spans of one text into line/column errors.
pub(crate) struct Locator<'a> {
    file: &'a str,
    text: &'a str,
}

impl<'a> Locator<'a> {
    pub(crate) fn new(file: &'a str, text: &'a str) -> Self {
        Self { file, text }
    }

    /// 1-based (line, column) of byte `offset` (clamped to the text; columns count characters).
    pub(crate) fn line_col(&self, offset: usize) -> (usize, usize) {
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let start = before.rfind('\n').map_or(0, |i| i + 1);
        (line, before[start..].chars().count() + 1)
    }

    /// An error at `span` (a byte range of the text) about `key`.
    pub(crate) fn at(&self, span: std::ops::Range<usize>, key: impl Into<String>, message: impl Into<String>) -> SceneFileError {
        let (line, column) = self.line_col(span.start);
        SceneFileError { file: self.file.to_string(), line, column, key: key.into(), message: message.into() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_become_lines_and_columns() {
        let l = Locator::new("f.toml", "a = 1\nbé = 2\n");
        assert_eq!(l.line_col(0), (1, 1));
        assert_eq!(l.line_col(6), (2, 1));
        assert_eq!(l.line_col(9), (2, 3), "columns count characters, not bytes");
        assert_eq!(l.line_col(1000), (3, 1));
        let e = l.at(6..7, "b", "bad\n  value");
        assert_eq!(e.to_string(), "f.toml:2:1: `b`: bad value");
    }
}
