// libFuzzer target: gantry trial files (what `feedtune trials` reads) and their `gantry`
// block, through the reader's file entry (tests/fuzz/fuzz_readers.h).
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return feedtune::fuzz::fuzz_one(feedtune::fuzz::Reader::kGantry, data, size);
}
