// .npy and .npz: the header is numpy's format 1.0 layout, data round-trip for every dtype, the
// zip structure of .npz is valid (CRCs checked independently of zlib), damaged input is refused,
// and numpy.load reads both (where a python3 with numpy is found; skipped otherwise).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "dgcs/error.h"
#include "dgcs/io/atomic_file.h"
#include "dgcs/io/npy.h"

namespace {

namespace fs = std::filesystem;
using dgcs::NpyDtype;

std::uint32_t crc32_ref(const std::string& s, size_t at, size_t n) {
  std::uint32_t c = 0xffffffffu;
  for (size_t i = at; i < at + n; ++i) {
    c ^= std::uint8_t(s[i]);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c ^ 0xffffffffu;
}
std::uint32_t le16(const std::string& s, size_t at) {
  return std::uint32_t(std::uint8_t(s[at])) | std::uint32_t(std::uint8_t(s[at + 1])) << 8;
}
std::uint32_t le32(const std::string& s, size_t at) { return le16(s, at) | le16(s, at + 2) << 16; }

fs::path temp_dir(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / ("dgcs_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(NpyEncode, HeaderIsNumpyFormat10) {
  std::vector<float> v(4 * 64 * 128);
  for (size_t i = 0; i < v.size(); ++i) v[i] = float(i) * 0.5f;
  const std::string b = dgcs::encode_npy({4, 64, 128}, v.data());
  ASSERT_GE(b.size(), 10u);
  EXPECT_EQ(b.substr(0, 6), std::string("\x93NUMPY", 6));
  EXPECT_EQ(int(b[6]), 1);
  EXPECT_EQ(int(b[7]), 0);
  const size_t hlen = le16(b, 8);
  EXPECT_EQ((10 + hlen) % 64, 0u) << "header padded to 64 bytes";
  const std::string header = b.substr(10, hlen);
  EXPECT_EQ(header.back(), '\n');
  EXPECT_EQ(header.substr(0, header.find_last_not_of(" \n") + 1),
            "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 64, 128), }");
  ASSERT_EQ(b.size(), 10 + hlen + v.size() * 4);
  EXPECT_EQ(b.compare(10 + hlen, std::string::npos, reinterpret_cast<const char*>(v.data()), v.size() * 4), 0);
}

TEST(NpyEncode, ShapesOfEveryRank) {
  const double d[6] = {1, 2, 3, 4, 5, 6};
  auto dict = [](const std::string& b) {
    const std::string h = b.substr(10, le16(b, 8));
    return h.substr(0, h.find_last_not_of(" \n") + 1);
  };
  EXPECT_EQ(dict(dgcs::encode_npy({6}, d)), "{'descr': '<f8', 'fortran_order': False, 'shape': (6,), }");
  EXPECT_EQ(dict(dgcs::encode_npy({}, d)), "{'descr': '<f8', 'fortran_order': False, 'shape': (), }");
  EXPECT_EQ(dict(dgcs::encode_npy({2, 0, 3}, static_cast<const double*>(nullptr))),
            "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 0, 3), }");
  const std::int32_t i[1] = {7};
  EXPECT_EQ(dict(dgcs::encode_npy({1, 1}, i)), "{'descr': '<i4', 'fortran_order': False, 'shape': (1, 1), }");
  const std::uint8_t u[1] = {7};
  EXPECT_EQ(dict(dgcs::encode_npy({1}, u)), "{'descr': '|u1', 'fortran_order': False, 'shape': (1,), }");
  EXPECT_THROW(dgcs::encode_npy({3}, static_cast<const float*>(nullptr)), dgcs::Error);
}

template <class T>
void expect_round_trip(const std::vector<std::size_t>& shape, const std::vector<T>& v, NpyDtype dtype) {
  const dgcs::NpyArray a = dgcs::decode_npy(dgcs::encode_npy(shape, v.data()));
  EXPECT_EQ(a.dtype, dtype);
  EXPECT_EQ(a.shape, shape);
  EXPECT_EQ(a.count(), v.size());
  EXPECT_EQ(a.values<T>(), v);
}

TEST(NpyDecode, RoundTripsEveryDtype) {
  expect_round_trip<float>({2, 3}, {1.5f, -2.0f, 3.25f, 1e-30f, -0.0f, 7e30f}, NpyDtype::kFloat32);
  expect_round_trip<double>({3}, {1.0 / 3, -1e300, 5e-324}, NpyDtype::kFloat64);
  expect_round_trip<std::int32_t>({2, 2, 1}, {INT32_MIN, -1, 0, INT32_MAX}, NpyDtype::kInt32);
  expect_round_trip<std::uint8_t>({5}, {0, 1, 127, 128, 255}, NpyDtype::kUInt8);
  expect_round_trip<float>({}, {42.0f}, NpyDtype::kFloat32);
  expect_round_trip<float>({0, 4}, {}, NpyDtype::kFloat32);
  const float f[2] = {1, 2};
  EXPECT_THROW(dgcs::decode_npy(dgcs::encode_npy({2}, f)).values<double>(), dgcs::Error);
}

// Headers as numpy writes them in other versions and spacing.
std::string npy_by_hand(int major, const std::string& dict, const std::string& data) {
  std::string h = dict;
  const size_t pre = major == 1 ? 10 : 12;
  while ((pre + h.size() + 1) % 64) h += ' ';
  h += '\n';
  std::string b("\x93NUMPY", 6);
  b.push_back(char(major));
  b.push_back('\0');
  for (size_t i = 0; i < (major == 1 ? 2u : 4u); ++i) b.push_back(char((h.size() >> (8 * i)) & 0xff));
  return b + h + data;
}

TEST(NpyDecode, ReadsOtherHeaderForms) {
  const std::int32_t v[3] = {1, -2, 3};
  const std::string data(reinterpret_cast<const char*>(v), sizeof v);
  for (const std::string& dict : {std::string("{'descr': '<i4', 'fortran_order': False, 'shape': (3,), }"),
                                  std::string("{\"shape\": (3,), \"fortran_order\": False, \"descr\": \"<i4\"}"),
                                  std::string("{'descr':'<i4','fortran_order':False,'shape':(3,)}")}) {
    for (int major : {1, 2, 3}) {
      const dgcs::NpyArray a = dgcs::decode_npy(npy_by_hand(major, dict, data));
      EXPECT_EQ(a.shape, std::vector<std::size_t>{3});
      EXPECT_EQ(a.values<std::int32_t>(), (std::vector<std::int32_t>{1, -2, 3})) << dict;
    }
  }
}

TEST(NpyDecode, RefusesWhatItCannotRead) {
  const float f[4] = {1, 2, 3, 4};
  const std::string data(reinterpret_cast<const char*>(f), sizeof f);
  auto refuses = [](const std::string& bytes, const std::string& word) {
    try {
      dgcs::decode_npy(bytes);
      ADD_FAILURE() << "no error, expected one about " << word;
    } catch (const dgcs::Error& e) {
      EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
    }
  };
  refuses("not an npy file at all", "magic");
  refuses(npy_by_hand(1, "{'descr': '>f4', 'fortran_order': False, 'shape': (4,), }", data), "dtype");
  refuses(npy_by_hand(1, "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 2), }", data), "Fortran");
  refuses(npy_by_hand(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (5,), }", data), "bytes");
  refuses(npy_by_hand(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (3,), }", data), "bytes");
  refuses(npy_by_hand(1, "{'descr': '<f4', 'shape': (4,), }", data), "fortran_order");
  refuses(npy_by_hand(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (4,), 'x': 1}", data), "unexpected key");
  refuses(npy_by_hand(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (4,)", data), "expected");
  refuses(npy_by_hand(4, "{'descr': '<f4', 'fortran_order': False, 'shape': (4,), }", data), "version");
  const std::string good = dgcs::encode_npy({4}, f);
  refuses(good.substr(0, 30), "truncated");
}

TEST(NpySave, WritesAtomicallyAndLoads) {
  const fs::path dir = temp_dir("npy");
  const std::string path = (dir / "t.npy").string();
  const std::vector<double> v = {1, 2, 3, 4, 5, 6};
  dgcs::save_npy(path, {3, 2}, v.data());
  const dgcs::NpyArray a = dgcs::load_npy(path);
  EXPECT_EQ(a.shape, (std::vector<std::size_t>{3, 2}));
  EXPECT_EQ(a.values<double>(), v);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  EXPECT_THROW(dgcs::load_npy((dir / "missing.npy").string()), dgcs::Error);
  dgcs::write_file_atomic(path, "garbage");
  try {
    dgcs::load_npy(path);
    FAIL() << "no error";
  } catch (const dgcs::Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << "the message names the file: " << e.what();
  }
  fs::remove_all(dir);
}

TEST(NpzEncode, IsAZipOfStoredNpyEntries) {
  const std::vector<float> a = {1, 2, 3, 4, 5, 6};
  const std::vector<std::int32_t> b = {7, 8, 9};
  const std::vector<dgcs::NpzEntry> entries = {{"a", NpyDtype::kFloat32, {2, 3}, a.data()},
                                               {"b_ints", NpyDtype::kInt32, {3}, b.data()}};
  const std::string z = dgcs::encode_npz(entries);
  // End of central directory: the last 22 bytes (no comment).
  ASSERT_GE(z.size(), 22u);
  const size_t eocd = z.size() - 22;
  ASSERT_EQ(le32(z, eocd), 0x06054b50u);
  EXPECT_EQ(le16(z, eocd + 8), 2u);
  EXPECT_EQ(le16(z, eocd + 10), 2u);
  const size_t cd_size = le32(z, eocd + 12), cd_at = le32(z, eocd + 16);
  EXPECT_EQ(cd_at + cd_size, eocd);
  size_t at = cd_at;
  for (size_t k = 0; k < entries.size(); ++k) {
    ASSERT_EQ(le32(z, at), 0x02014b50u) << "central header " << k;
    EXPECT_EQ(le16(z, at + 10), 0u) << "stored";
    const std::uint32_t crc = le32(z, at + 16), csize = le32(z, at + 20), usize = le32(z, at + 24);
    const size_t name_len = le16(z, at + 28), extra = le16(z, at + 30), comment = le16(z, at + 32);
    const size_t local = le32(z, at + 42);
    const std::string name = z.substr(at + 46, name_len);
    EXPECT_EQ(name, entries[k].name + ".npy");
    EXPECT_EQ(csize, usize);
    // The local header agrees, and the stored bytes are the .npy file with that CRC.
    ASSERT_EQ(le32(z, local), 0x04034b50u);
    EXPECT_EQ(le16(z, local + 8), 0u);
    EXPECT_EQ(le32(z, local + 14), crc);
    EXPECT_EQ(le32(z, local + 18), csize);
    EXPECT_EQ(le32(z, local + 22), usize);
    ASSERT_EQ(le16(z, local + 26), name_len);
    EXPECT_EQ(z.substr(local + 30, name_len), name);
    const size_t data_at = local + 30 + name_len + le16(z, local + 28);
    EXPECT_EQ(crc32_ref(z, data_at, csize), crc);
    const std::string npy = z.substr(data_at, csize);
    EXPECT_EQ(npy, dgcs::encode_npy(entries[k].dtype, entries[k].shape, entries[k].data));
    at += 46 + name_len + extra + comment;
  }
  EXPECT_EQ(at, eocd);
}

TEST(NpzEncode, RefusesBadNames) {
  const float f[1] = {1};
  EXPECT_THROW(dgcs::encode_npz({{"", NpyDtype::kFloat32, {1}, f}}), dgcs::Error);
  EXPECT_THROW(dgcs::encode_npz({{"a", NpyDtype::kFloat32, {1}, f}, {"a", NpyDtype::kFloat32, {1}, f}}), dgcs::Error);
  EXPECT_THROW(dgcs::encode_npz({{"a\\b", NpyDtype::kFloat32, {1}, f}}), dgcs::Error);
  EXPECT_THROW(dgcs::encode_npz({{std::string("a\nb"), NpyDtype::kFloat32, {1}, f}}), dgcs::Error);
  EXPECT_THROW(dgcs::encode_npz({{"x", NpyDtype::kFloat32, {2}, nullptr}}), dgcs::Error);
  EXPECT_NO_THROW(dgcs::encode_npz({}));
}

// A python3 that imports numpy, or "" when there is none.
std::string python_with_numpy() {
  for (const char* py : {"python3", "/usr/bin/python3"}) {
    const std::string cmd = std::string(py) + " -c 'import numpy' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return py;
  }
  return "";
}

TEST(NpyNumpy, NumpyLoadReadsNpyAndNpz) {
  const std::string py = python_with_numpy();
  if (py.empty()) GTEST_SKIP() << "no python3 with numpy here (Debian: python3-numpy)";
  const fs::path dir = temp_dir("npy_numpy");
  std::vector<float> f(4 * 64 * 128);
  for (size_t i = 0; i < f.size(); ++i) f[i] = float(i % 1000) * 0.25f - 7.0f;
  const std::vector<double> d = {1.0 / 3, -2.5e-300};
  const std::vector<std::int32_t> n = {-5, 0, 2147483647, -2147483647 - 1, 3, 4};
  const std::vector<std::uint8_t> u = {0, 255, 7};
  dgcs::save_npy((dir / "f.npy").string(), {4, 64, 128}, f.data());
  dgcs::save_npy((dir / "s.npy").string(), {}, d.data());
  dgcs::save_npz((dir / "all.npz").string(), {{"f", NpyDtype::kFloat32, {4, 64, 128}, f.data()},
                                              {"d", NpyDtype::kFloat64, {2}, d.data()},
                                              {"n", NpyDtype::kInt32, {2, 3}, n.data()},
                                              {"u", NpyDtype::kUInt8, {3}, u.data()},
                                              {"empty", NpyDtype::kFloat32, {0, 3}, nullptr}});
  const std::string script = (dir / "check.py").string();
  dgcs::write_file_atomic(script, R"(import sys, numpy as np
d = sys.argv[1]
f = np.load(d + '/f.npy')
ref = (np.arange(4 * 64 * 128) % 1000).astype(np.float32) * np.float32(0.25) - np.float32(7)
assert f.dtype == np.float32 and f.shape == (4, 64, 128) and f.flags.c_contiguous, (f.dtype, f.shape)
assert np.array_equal(f.ravel(), ref)
s = np.load(d + '/s.npy')
assert s.shape == () and s.dtype == np.float64 and s == 1.0 / 3
z = np.load(d + '/all.npz')
assert sorted(z.files) == ['d', 'empty', 'f', 'n', 'u'], z.files
assert np.array_equal(z['f'], f)
assert z['d'].dtype == np.float64 and z['d'][1] == -2.5e-300
assert z['n'].dtype == np.int32 and z['n'].tolist() == [[-5, 0, 2147483647], [-2147483648, 3, 4]]
assert z['u'].dtype == np.uint8 and z['u'].tolist() == [0, 255, 7]
assert z['empty'].shape == (0, 3)
print('numpy-ok')
)");
  const std::string cmd = py + " " + script + " " + dir.string() + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[512];
  while (fgets(buf, sizeof buf, p)) out += buf;
  const int rc = pclose(p);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("numpy-ok"), std::string::npos) << out;
  fs::remove_all(dir);
}

// read_npz + npz_require / npz_values: entries picked by name, dtype and shape checked, the file
// and the entry named in every error.
TEST(Npz, RequireChecksDtypeAndShapeAndNamesFileAndEntry) {
  const fs::path dir = temp_dir("npz_require");
  const std::string path = (dir / "a.npz").string();
  const std::vector<double> x = {1, 2, 3, 4, 5, 6};
  const std::vector<std::int32_t> inst = {0, 1, 1};
  dgcs::save_npz(path, {{"x", dgcs::NpyDtype::kFloat64, {3, 2}, x.data()}, {"instance", dgcs::NpyDtype::kInt32, {3}, inst.data()}});
  const dgcs::NpzFile z = dgcs::read_npz(path);
  EXPECT_EQ(z.path, path);
  std::vector<std::size_t> shape;
  EXPECT_EQ(dgcs::npz_values<double>(z, "x", {dgcs::kNpyAnyExtent, 2}, &shape), x);
  EXPECT_EQ(shape, (std::vector<std::size_t>{3, 2}));
  EXPECT_EQ(dgcs::npz_values<std::int32_t>(z, "instance", {3}), inst);
  EXPECT_EQ(dgcs::npz_require(z, "x").shape, (std::vector<std::size_t>{3, 2}));
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const dgcs::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message([&] { dgcs::npz_require(z, "mode"); }), path + ": no entry 'mode'");
  EXPECT_EQ(message([&] { dgcs::npz_values<float>(z, "x", {3, 2}); }),
            path + ": entry 'x' must be float32 of shape (3, 2), holds float64 of shape (3, 2)");
  EXPECT_EQ(message([&] { dgcs::npz_values<double>(z, "x", {dgcs::kNpyAnyExtent, 28}); }),
            path + ": entry 'x' must be float64 of shape (*, 28), holds float64 of shape (3, 2)");
  EXPECT_EQ(message([&] { dgcs::npz_values<std::int32_t>(z, "instance", {4}); }),
            path + ": entry 'instance' must be int32 of shape (4,), holds int32 of shape (3,)");
  EXPECT_EQ(message([&] { dgcs::npz_values<std::int32_t>(z, "instance", {3, 1}); }),
            path + ": entry 'instance' must be int32 of shape (3, 1), holds int32 of shape (3,)");
  // an entry that is no .npy
  dgcs::NpzFile broken = z;
  broken.npy_bytes[0] = "not an npy";
  EXPECT_NE(message([&] { dgcs::npz_require(broken, "x"); }).find(path + ": entry 'x': npy: not an .npy file"), std::string::npos);
  dgcs::write_file_atomic(path, "not a zip at all, certainly not");
  EXPECT_NE(message([&] { dgcs::read_npz(path); }).find(path + ": not a readable .npz"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
