// What the operator reads when a reader refuses a file: the path once, then what is wrong, in
// printable text of bounded length. The readers quote the cell they could not parse; in a binary
// file that "cell" is kilobytes of raw bytes, which shown as they are are unreadable and widen
// the page past the window. So an empty file and a binary one are named as such, before any
// reader's message about them, and a quoted excerpt is cut to kMaxQuoted characters.
#pragma once

#include <QString>
#include <string>

namespace motorlab::app {

inline constexpr int kMaxQuoted = 40;

QString fileRefusal(const QString& path, const std::string& readerMessage);

}  // namespace motorlab::app
