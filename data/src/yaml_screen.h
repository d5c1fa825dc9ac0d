#pragma once
// Private: strict whitelist check of omniloc's YAML files before OpenCV parses them.
// OpenCV 4.6's YAML parser loops forever on some malformed inputs (found by fuzzing,
// tests/fuzz), so only this grammar, what cv::FileStorage writes plus comments, reaches it:
//
//   file     := ["%YAML:1.0" | "%YAML 1.0"] ["---"] entry+      (one directive, one marker, alone)
//   entry    := key ":" " " value | key ":" block | key ":" " !!opencv-matrix" matrix
//   block    := deeper lines, all "key: ..." (a map) or all "- ..." (a sequence)
//   item     := "-" " " (scalar | flow_map) | "-" block_map
//   value    := scalar | "[" [scalar ("," scalar)*] "]" | flow_map
//   flow_map := "{" [key ":" " " scalar ("," key ":" " " scalar)*] "}"
//   matrix   := deeper map of rows, cols (integers in [1, 10000]), dt ([1-4]?[ucwsifd]), data (flow seq)
//   key      := [A-Za-z_][A-Za-z0-9_]*     scalar := [A-Za-z0-9_.+-]+ | '"' printable, no '"' '\' '"'
//
// Indentation by spaces only, every block deeper than its parent, a dedent returns to an
// enclosing level, at most 4 levels. Flow collections may continue over lines indented deeper
// than the line that opened them. Comments: whole lines ("# ...") outside flow collections, or
// " # ..." after a value or a flow item. Anything else is an InputError "file:line: what".

#include <omniloc/data/error.h>

#include <istream>
#include <string>

namespace omniloc::data::detail {

void screenYaml(std::istream& in, const std::string& file);

}  // namespace omniloc::data::detail
