// SHA-256 of the dataset checksums against FIPS 180-4 / NIST test vectors.
#include <gtest/gtest.h>

#include <string>

#include "dgcs/dataset/sha256.h"

TEST(DatasetSha256, KnownVectors) {
  EXPECT_EQ(dgcs::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(dgcs::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(dgcs::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(dgcs::sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(DatasetSha256, PiecewiseEqualsWhole) {
  std::string s;
  for (int i = 0; i < 1000; ++i) s += char(i * 7 + 3);
  for (size_t cut : {0, 1, 55, 56, 63, 64, 65, 127, 500}) {
    dgcs::Sha256 h;
    h.update(s.substr(0, cut));
    h.update(s.substr(cut));
    EXPECT_EQ(h.hex_digest(), dgcs::sha256_hex(s)) << cut;
  }
}
