// The memory budget, generated from the capacities: every fixed-capacity object of the
// board configuration and its bytes, as the markdown table docs/memory_budget.md holds.
#pragma once

#include <string>

namespace swba::memory_budget {

// The table (markdown, one row per object, then the total), deterministic.
std::string MarkdownTable();

// The table between these markers in docs/memory_budget.md is the generated one.
constexpr const char* kBeginMarker = "<!-- memory-table:begin (generated: swba_memory_budget --update docs/memory_budget.md) -->";
constexpr const char* kEndMarker = "<!-- memory-table:end -->";

// The part of `doc` between the markers (empty if they are missing).
std::string ExtractTable(const std::string& doc);
// `doc` with the part between the markers replaced by `table`; false if markers missing.
bool ReplaceTable(std::string* doc, const std::string& table);

}  // namespace swba::memory_budget
