//! YAML text to a tree of [`YNode`]s that keep what parameter files need:
//! the scalar style (quoted or not) and every node's position.

#[allow(unused_imports)]
use crate::prelude::*;

use yaml_rust2::parser::{Event, MarkedEventReceiver, Parser};
use yaml_rust2::scanner::{Marker, TScalarStyle};

/// A position in the text, 1-based.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Pos {
    pub(super) line: usize,
    pub(super) col: usize,
}

impl Pos {
    fn from_marker(m: &Marker) -> Self {
        Self { line: m.line(), col: m.col() + 1 }
    }
}

/// A YAML node with its position, as far as parameter files need.
#[derive(Debug, Clone)]
pub(super) enum YNode {
    Scalar { text: String, quoted: bool, pos: Pos },
    Seq { items: Vec<YNode>, pos: Pos },
    Map { entries: Vec<(YNode, YNode)>, pos: Pos },
    Alias { pos: Pos },
}

impl YNode {
    pub(super) fn pos(&self) -> Pos {
        match self {
            Self::Scalar { pos, .. } | Self::Seq { pos, .. } | Self::Map { pos, .. } | Self::Alias { pos } => *pos,
        }
    }
}

enum Open {
    Seq(Vec<YNode>, Pos),
    Map(Vec<YNode>, Pos),
}

/// Builds [`YNode`] trees from yaml-rust2's events (which, unlike its `Yaml`
/// tree, keep the scalar style and the position).
#[derive(Default)]
struct TreeBuilder {
    stack: Vec<Open>,
    docs: Vec<YNode>,
}

impl TreeBuilder {
    fn push(&mut self, node: YNode) {
        match self.stack.last_mut() {
            Some(Open::Seq(children, _) | Open::Map(children, _)) => children.push(node),
            None => self.docs.push(node),
        }
    }
}

impl MarkedEventReceiver for TreeBuilder {
    fn on_event(&mut self, ev: Event, mark: Marker) {
        let pos = Pos::from_marker(&mark);
        match ev {
            Event::Scalar(text, style, _, _) => self.push(YNode::Scalar {
                text,
                quoted: matches!(style, TScalarStyle::SingleQuoted | TScalarStyle::DoubleQuoted),
                pos,
            }),
            Event::Alias(_) => self.push(YNode::Alias { pos }),
            Event::SequenceStart(..) => self.stack.push(Open::Seq(Vec::new(), pos)),
            Event::MappingStart(..) => self.stack.push(Open::Map(Vec::new(), pos)),
            Event::SequenceEnd | Event::MappingEnd => {
                let node = match self.stack.pop() {
                    Some(Open::Seq(items, pos)) => YNode::Seq { items, pos },
                    Some(Open::Map(children, pos)) => {
                        let mut entries = Vec::with_capacity(children.len() / 2);
                        let mut it = children.into_iter();
                        while let (Some(k), Some(v)) = (it.next(), it.next()) {
                            entries.push((k, v));
                        }
                        YNode::Map { entries, pos }
                    }
                    // The parser never closes what it did not open.
                    None => return,
                };
                self.push(node);
            }
            Event::Nothing | Event::StreamStart | Event::StreamEnd | Event::DocumentStart | Event::DocumentEnd => {}
        }
    }
}

/// Parses `text` into documents; the error is the scanner's message with
/// line and column.
pub(super) fn parse_yaml(text: &str) -> Result<Vec<YNode>, String> {
    let mut builder = TreeBuilder::default();
    Parser::new_from_str(text)
        .load(&mut builder, true)
        .map_err(|e| format!("{} at line {} column {}", e.info(), e.marker().line(), e.marker().col() + 1))?;
    Ok(builder.docs)
}
