// core/io: results folders written whole or not at all (OutputFolder, its lock and manifest), and
// the readers' handling of hostile text files: a BOM, a folder given as a file, a huge or binary
// field echoed in an error.
#include "capwatch/core/error.hpp"
#include "capwatch/core/io/csv.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/core/io/ini.hpp"
#include "capwatch/core/io/pairs_csv.hpp"
#include "capwatch/testing/temp_dir.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

namespace capwatch {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

const std::string kBom = "\xef\xbb\xbf";

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

// Names in `dir` that start with `prefix` (leftover temporary folders, lock files).
std::vector<std::string> entries_starting(const std::string& dir, const std::string& prefix) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) == 0) names.push_back(n);
  }
  std::sort(names.begin(), names.end());
  return names;
}

TEST(Files, Fnv1a64MatchesTheReferenceValues) {
  // Proves the checksum is FNV-1a 64 (the published test vectors), so manifests are portable.
  EXPECT_EQ(fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(fnv1a64("foobar"), 0x85944171f73967e8ULL);
}

TEST(Files, OutputFolderAppearsOnlyAtCommitWithItsManifest) {
  // Proves the folder is invisible while written, appears whole at commit with a manifest that
  // verifies, and leaves no temporary folder or lock file behind.
  TempDir dir;
  const std::string out = dir.path("out");
  {
    OutputFolder folder(out, "--out");
    write_file_atomic(folder.file("a.csv"), "h\n1\n2\n");
    EXPECT_FALSE(fs::exists(out));
    folder.commit();
  }
  ASSERT_TRUE(fs::is_directory(out));
  const std::vector<ManifestEntry> m = verify_manifest(out, {"a.csv"});
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].file, "a.csv");
  EXPECT_EQ(m[0].lines, 3u);
  EXPECT_EQ(m[0].bytes, 6u);
  EXPECT_EQ(m[0].fnv1a64, fnv1a64("h\n1\n2\n"));
  EXPECT_EQ(entries_starting(dir.path(), "out"), std::vector<std::string>{"out"});
}

TEST(Files, OutputFolderWithoutCommitLeavesTheOldFolderAndCommitReplacesIt) {
  // Proves an interrupted writer (no commit) changes nothing, and a committed one replaces the
  // earlier results folder as a whole (its old files are gone).
  TempDir dir;
  const std::string out = dir.path("out");
  {
    OutputFolder first(out, "--out");
    write_file_atomic(first.file("old.txt"), "old\n");
    first.commit();
  }
  {
    OutputFolder failed(out, "--out");
    write_file_atomic(failed.file("new.txt"), "half");
  }  // an exception would unwind here the same way
  EXPECT_TRUE(fs::exists(out + "/old.txt"));
  EXPECT_FALSE(fs::exists(out + "/new.txt"));
  EXPECT_EQ(entries_starting(dir.path(), "out"), std::vector<std::string>{"out"});
  {
    OutputFolder second(out, "--out");
    write_file_atomic(second.file("new.txt"), "new\n");
    second.commit();
  }
  EXPECT_FALSE(fs::exists(out + "/old.txt"));
  EXPECT_EQ(read_text_file(out + "/new.txt"), "new\n");
  verify_manifest(out, {"new.txt"});
  EXPECT_EQ(entries_starting(dir.path(), "out"), std::vector<std::string>{"out"});
}

TEST(Files, AnOutputThatWouldReplaceAnInputOfTheCommandIsRefused) {
  // Proves the input record: while an InputRecord lives, a file output that is a file the command
  // read (by another name too: a hard link) and a results folder that holds one are refused,
  // naming the output's field and the input, and the input is unchanged. Reads outside a record,
  // and after it ends, refuse nothing, so separate commands in one process never collide; the
  // manifest a results folder reads of itself to be replaced is no input.
  TempDir dir;
  const std::string cell = dir.file("cell.ini", "[cell]\nname = c\n");
  const std::string out = dir.path("out"), shard = dir.path("shard");
  for (const std::string& folder : {out, shard}) {
    OutputFolder first(folder, "--out");
    write_file_atomic(first.file("a.csv"), "h\n1\n");
    first.commit();
  }
  (void)read_text_file(cell);  // no record: nothing remembered
  EXPECT_EQ(error_of([&] { write_file_atomic(cell, "x\n", "--out"); }), "(no error)");
  write_file_atomic(cell, "[cell]\nname = c\n");
  fs::create_hard_link(cell, dir.path("alias.ini"));  // after the atomic write's new inode
  {
    const InputRecord record;
    EXPECT_EQ(read_text_file(cell, "--cell"), "[cell]\nname = c\n");
    for (const std::string& target : {cell, dir.path("alias.ini")}) {
      const std::string e = error_of([&] { write_file_atomic(target, "replaced\n", "--out"); });
      EXPECT_NE(e.find("--out: is an input of this command (read as " + cell + ")"),
                std::string::npos)
          << e;
    }
    EXPECT_EQ(read_text_file(cell), "[cell]\nname = c\n");
    // A results folder replaced by a later run: its own manifest is read, and it is not an input.
    EXPECT_EQ(error_of([&] {
                OutputFolder again(out, "--out");
                write_file_atomic(again.file("a.csv"), "h\n2\n");
                again.commit();
              }),
              "(no error)");
    // A results folder holding a file the command read (written before the command).
    (void)read_text_file(shard + "/a.csv", "DIR");
    const std::string e = error_of([&] { OutputFolder over(shard, "--out"); });
    EXPECT_NE(e.find("--out: holds " + shard + "/a.csv, an input of this command"),
              std::string::npos)
        << e;
    // A file the command wrote itself and reads back is no input: it may write it again.
    const std::string own = dir.path("own.txt");
    write_file_atomic(own, "1\n", "--out");
    (void)read_text_file(own);
    EXPECT_EQ(error_of([&] { write_file_atomic(own, "2\n", "--out"); }), "(no error)");
    {
      const InputRecord nested;  // shares the outer record
      EXPECT_NE(error_of([&] { write_file_atomic(cell, "x\n", "--out"); }), "(no error)");
    }
    EXPECT_NE(error_of([&] { write_file_atomic(cell, "x\n", "--out"); }), "(no error)");
  }
  EXPECT_EQ(read_text_file(out + "/a.csv"), "h\n2\n");
  EXPECT_EQ(read_text_file(shard + "/a.csv"), "h\n1\n");
  EXPECT_EQ(error_of([&] { write_file_atomic(cell, "x\n", "--out"); }), "(no error)");
}

TEST(Files, ASecondWriterIsRefusedWhileTheFirstHoldsTheFolder) {
  // Proves the lock: a second OutputFolder of the same folder (another open file description, as
  // another process has) is refused with an InputError naming the lock, and is allowed again once
  // the first is gone. The first writer's result is what remains.
  TempDir dir;
  const std::string out = dir.path("out");
  {
    OutputFolder first(out, "--out");
    write_file_atomic(first.file("a.txt"), "first\n");
    const std::string e = error_of([&] { OutputFolder second(out, "--out"); });
    EXPECT_NE(e.find("another capwatch is writing this folder"), std::string::npos) << e;
    EXPECT_NE(e.find("out.capwatch-lock"), std::string::npos) << e;
    first.commit();
  }
  EXPECT_EQ(read_text_file(out + "/a.txt"), "first\n");
  EXPECT_EQ(error_of([&] { OutputFolder again(out, "--out"); }), "(no error)");
}

TEST(Files, OutputFolderRefusesAFolderThatIsNotAResultsFolder) {
  // Proves a mistyped --out (a folder of other files or of subfolders, or a file) is refused and
  // left untouched, while a results folder from before manifests (the same file names) is replaced.
  TempDir dir;
  const std::string mine = dir.file("docs/notes.txt", "keep\n");
  std::string e = error_of([&] {
    OutputFolder f(dir.path("docs"), "--out");
    write_file_atomic(f.file("table.md"), "new\n");
    f.commit();
  });
  EXPECT_NE(e.find("is not a capwatch results folder"), std::string::npos) << e;
  EXPECT_NE(e.find("'notes.txt'"), std::string::npos) << e;
  EXPECT_EQ(read_text_file(mine), "keep\n");
  dir.file("tree/sub/x.txt", "keep\n");
  e = error_of([&] { OutputFolder f(dir.path("tree"), "--out"); });
  EXPECT_NE(e.find("holds 'sub'"), std::string::npos) << e;
  const std::string old = dir.file("old/table.md", "old\n");
  {
    OutputFolder f(dir.path("old"), "--out");
    write_file_atomic(f.file("table.md"), "new\n");
    f.commit();
  }
  EXPECT_EQ(read_text_file(old), "new\n");
  e = error_of([&] { OutputFolder f(mine, "--out"); });
  EXPECT_NE(e.find("exists and is not a folder"), std::string::npos) << e;
  e = error_of([&] { OutputFolder f(dir.path("a") + std::string("\0b", 2), "--out"); });
  EXPECT_NE(e.find("NUL"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(dir.path("a")));
}

TEST(Files, OutputFolderNeverDeletesWhatIsNotItsOwn) {
  // Proves the three ways a results folder could have taken user files with it are closed: a
  // folder holding a user's own manifest.csv (another format) or files a capwatch manifest does not
  // list is refused and left as it was; a user's "<out>.lock" (yarn.lock for --out yarn) is not
  // the lock and survives; and only "<out>.tmp-<digits>" counts as a stale temporary folder.
  TempDir dir;
  const std::string theirs = dir.file("data/manifest.csv", "name,size\nx,1\n");
  const std::string more = dir.file("data/more.txt", "keep\n");
  std::string e = error_of([&] { OutputFolder f(dir.path("data"), "--out"); });
  EXPECT_NE(e.find("is not a capwatch results folder"), std::string::npos) << e;
  EXPECT_EQ(read_text_file(theirs), "name,size\nx,1\n");
  EXPECT_EQ(read_text_file(more), "keep\n");
  {  // A capwatch results folder, then a file the user added to it.
    OutputFolder f(dir.path("res"), "--out");
    write_file_atomic(f.file("table.md"), "t\n");
    f.commit();
  }
  const std::string added = dir.file("res/figures/plot.png", "png");
  e = error_of([&] { OutputFolder f(dir.path("res"), "--out"); });
  EXPECT_NE(e.find("holds 'figures'"), std::string::npos) << e;
  EXPECT_EQ(read_text_file(added), "png");
  const std::string lock = dir.file("yarn.lock", "lockfile v1\n");
  const std::string notes = dir.file("yarn.tmp-notes/n.txt", "keep\n");
  {
    OutputFolder f(dir.path("yarn"), "--out");
    write_file_atomic(f.file("table.md"), "t\n");
    f.commit();
  }
  EXPECT_EQ(read_text_file(lock), "lockfile v1\n");
  EXPECT_EQ(read_text_file(notes), "keep\n");
  EXPECT_EQ(read_text_file(dir.path("yarn") + "/table.md"), "t\n");
}

TEST(Files, AFolderWithoutManifestIsJudgedByTheNamesToWriteBeforeTheWork) {
  // Proves that a command which names its files up front has a folder of other regular files and
  // no manifest refused at construction (before its work; without the names only commit could
  // tell it from a results folder of before manifests), that a folder holding just those names is
  // replaced, and that the refused folder is left as it was.
  TempDir dir;
  const std::string notes = dir.file("theirs/notes.txt", "keep\n");
  const std::string e = error_of([&] {
    OutputFolder f(dir.path("theirs"), "--out", {"cycles.csv", "summary.json"});
  });
  EXPECT_NE(e.find("--out: exists and is not a capwatch results folder (it holds 'notes.txt'"),
            std::string::npos)
      << e;
  EXPECT_EQ(read_text_file(notes), "keep\n");
  dir.file("old/summary.json", "{}\n");  // an earlier run's file, from before manifests
  {
    OutputFolder f(dir.path("old"), "--out", {"cycles.csv", "summary.json"});
    write_file_atomic(f.file("summary.json"), "{\"new\":1}\n");
    write_file_atomic(f.file("cycles.csv"), "t\n");
    f.commit();
  }
  EXPECT_EQ(read_text_file(dir.path("old/summary.json")), "{\"new\":1}\n");
}

TEST(Files, VerifyManifestNamesADeletedRowATruncationAndAnAlteredByte) {
  // Proves each kind of damage to a committed folder is found and named with the file.
  TempDir dir;
  auto make = [&](const std::string& name) {
    const std::string out = dir.path(name);
    OutputFolder f(out, "--out");
    write_file_atomic(f.file("rows.csv"), "id,v\n0,10\n1,11\n2,12\n");
    f.commit();
    return out;
  };
  const std::string deleted = make("deleted");
  write_file_atomic(deleted + "/rows.csv", "id,v\n0,10\n2,12\n");
  std::string e = error_of([&] { verify_manifest(deleted); });
  EXPECT_NE(e.find("rows.csv: has 3 lines, manifest.csv says 4 (rows deleted or added)"),
            std::string::npos) << e;
  const std::string truncated = make("truncated");
  write_file_atomic(truncated + "/rows.csv", "id,v\n0,10\n1,11\n2,1\n");
  e = error_of([&] { verify_manifest(truncated); });
  EXPECT_NE(e.find("has 19 bytes, manifest.csv says 20 (truncated or altered)"), std::string::npos)
      << e;
  const std::string altered = make("altered");
  write_file_atomic(altered + "/rows.csv", "id,v\n0,10\n1,19\n2,12\n");
  e = error_of([&] { verify_manifest(altered); });
  EXPECT_NE(e.find("checksum differs from manifest.csv"), std::string::npos) << e;
  e = error_of([&] { verify_manifest(make("incomplete"), {"other.csv"}); });
  EXPECT_NE(e.find("other.csv: not listed"), std::string::npos) << e;
  e = error_of([&] { verify_manifest(dir.path()); });
  EXPECT_NE(e.find("manifest.csv: missing"), std::string::npos) << e;
}

TEST(Readers, AUtf8BomIsSkippedByEveryTextReader) {
  // Proves a file saved with a byte order mark reads as the same file without one: CSV table,
  // pairs CSV, INI and read_text_file (without the skip, the first header or key holds the BOM).
  TempDir dir;
  const CsvTable t = read_csv_table(dir.file("t.csv", kBom + "a,b\n1,2\n"));
  ASSERT_EQ(t.header.size(), 2u);
  EXPECT_EQ(t.header[0], "a");
  const std::string pairs = std::string(kPairsInputHeader) + "\n0,0,0,1,0,0,0.1,0,1,0,1,1,0,0.1\n";
  EXPECT_EQ(read_pairs_csv(dir.file("p.csv", kBom + pairs)).size(), 1u);
  const IniFile ini = IniFile::read(dir.file("c.ini", kBom + "[robot]\nname = r\n"));
  ASSERT_EQ(ini.sections().size(), 1u);
  EXPECT_EQ(ini.sections()[0].name, "robot");
  EXPECT_EQ(read_text_file(dir.file("x.txt", kBom + "text")), "text");
  // A BOM elsewhere is data, and a lone 0xEF at the start is kept.
  EXPECT_EQ(read_text_file(dir.file("y.txt", "\xef" "ab")), "\xef" "ab");
}

TEST(Readers, AnEndlessOrHugeLineIsAnErrorNotUnboundedMemory) {
  // Proves the line readers stop at limits::line_bytes: a file whose first line is longer (no
  // newline in 16 MiB and more) given as a CSV or INI file is an InputError naming the file, line
  // and limit, where std::getline grew one line until memory ran out. /dev/zero, which never ends,
  // is refused before it is opened (not a regular file). Lines just below the limit still read,
  // and the last line without a newline is kept, as with std::getline.
  TempDir dir;
  const std::string huge = dir.file("huge.csv", std::string((16u << 20) + 10, 'x'));
  for (const std::string& path : {huge, std::string("/dev/zero")}) {
    const std::string expected = path == huge ? path + ":1: line longer than 16777216 bytes"
                                              : path + ": is not a regular file";
    for (const std::function<void()>& read :
         std::vector<std::function<void()>>{[&] { CsvReader r(path); r.next(); },
                                            [&] { IniFile::read(path); }}) {
      try {
        read();
        ADD_FAILURE() << "no error";
      } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
      }
    }
  }
  std::istringstream in("a,b\n" + std::string(1000, 'x') + "\nlast");
  std::string line;
  ASSERT_TRUE(read_line(in, line, "s", 1));
  EXPECT_EQ(line, "a,b");
  ASSERT_TRUE(read_line(in, line, "s", 2));
  EXPECT_EQ(line.size(), 1000u);
  ASSERT_TRUE(read_line(in, line, "s", 3));
  EXPECT_EQ(line, "last");
  EXPECT_FALSE(read_line(in, line, "s", 4));
}

TEST(Readers, AFolderOrAMissingFileIsNamedWithTheReason) {
  // Proves a folder given as a file says so (it used to read as an empty file), and a missing file
  // names its path and the system's reason.
  TempDir dir;
  const std::string folder = dir.path();
  for (const auto& read : std::vector<std::function<void()>>{
           [&] { read_csv_table(folder); }, [&] { read_pairs_csv(folder); },
           [&] { IniFile::read(folder); }, [&] { read_text_file(folder); }}) {
    EXPECT_EQ(error_of(read), folder + ": is a directory, not a file");
  }
  EXPECT_EQ(error_of([&] { IniFile::read(dir.path("none.ini")); }),
            dir.path("none.ini") + ": cannot open file: No such file or directory");
}

TEST(Readers, AHugeOrBinaryFieldIsCutAndEscapedInTheMessage) {
  // Proves the echo of input in errors is bounded and one line: a 100 KB header is cut to 80
  // characters with its length, a NUL or binary bytes in a field are escaped, not cut or split; an
  // INI file must be UTF-8 without NUL.
  TempDir dir;
  const std::string huge = dir.file("h.csv", std::string(100000, 'x') + "\n");
  std::string e = error_of([&] { read_pairs_csv(huge); });
  EXPECT_LT(e.size(), 400u) << e.substr(0, 400);
  EXPECT_NE(e.find("'" + std::string(80, 'x') + "'... (100000 bytes)"), std::string::npos);
  const std::string row = std::string("0,0,0,1,0,0,0.1,0,1,0,1,1,\0\x01", 28) + ",0.1\n";
  e = error_of([&] {
    read_pairs_csv(dir.file("b.csv", std::string(kPairsInputHeader) + "\n" + row));
  });
  EXPECT_NE(e.find("column bz1: '\\x00\\x01' is not a number"), std::string::npos) << e;
  e = error_of([&] { IniFile::read(dir.file("b.ini", "[s]\nnot a key \x01\x7f\n")); });
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  EXPECT_NE(e.find("got 'not a key \\x01\\x7f'"), std::string::npos) << e;
  // Text that is not UTF-8, or a NUL: refused at its line before it can become a name.
  e = error_of([&] { IniFile::read(dir.file("u.ini", "[s]\na = 1\n\x01\xff=1\n")); });
  EXPECT_NE(e.find("u.ini:3: byte 0xFF is not part of a valid UTF-8 character"), std::string::npos)
      << e;
  e = error_of([&] { IniFile::read(dir.file("n.ini", std::string("[s]\nname = r\0x\n", 15))); });
  EXPECT_NE(e.find("n.ini:2: byte 0x00 (NUL) in the text"), std::string::npos) << e;
  EXPECT_EQ(IniFile::read(dir.file("v.ini", "[s]\nname = caf\xc3\xa9\n")).sections()[0]
                .entries[0].value,
            "caf\xc3\xa9");
  e = error_of([&] { IniFile::read(dir.file("k.ini", "[s]\n" + std::string(5000, 'k') + "\n")); });
  EXPECT_LT(e.size(), 400u) << e.substr(0, 400);
}

TEST(Readers, AHugePathIsCutInTheMessage) {
  // Proves a file name is echoed like any other input: a 100 KB path (a hostile --config) gives a
  // bounded message that still says why the file could not be read.
  const std::string e = error_of([] { read_text_file(std::string(100000, 'p')); });
  EXPECT_LT(e.size(), 400u) << e.substr(0, 400);
  EXPECT_NE(e.find("... (100000 bytes): cannot open file: File name too long"), std::string::npos)
      << e.substr(0, 400);
}

}  // namespace
}  // namespace capwatch
