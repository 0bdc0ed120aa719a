// Durable atomic writes for results a later run trusts (resume): while a
// DurableWrites lives, the calling thread's core::WriteAtomically writes
// fsync the temporary before the rename and the folder after it. Scoped to
// a thread rather than set process-wide, and off elsewhere: a capture
// written wholesale into a temporary folder does not pay ~25 ms a file.
#pragma once

namespace studio4d::core {

class DurableWrites {
 public:
  DurableWrites();
  ~DurableWrites();
  DurableWrites(const DurableWrites&) = delete;
  DurableWrites& operator=(const DurableWrites&) = delete;
};

}  // namespace studio4d::core
