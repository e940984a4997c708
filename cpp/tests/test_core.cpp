#include <cmath>
#include "neuroceril/core.hpp"
#include "neuroceril/flat_map.hpp"
#include "neuroceril/network.hpp"

#include <gtest/gtest.h>

#include <string>
#include <unordered_map>
#include <unordered_set>

using namespace nc;

TEST(Bits, PackedDotEqualsFloatDot) {
    Rng rng(3);
    for (int n : {1, 63, 64, 65, 1000}) {
        Vec a = rng.pattern(n, Activation::Sign, 0, 1);
        Vec b = rng.pattern(n, Activation::Sign, 0, 1);
        Vec m = rng.pattern(n, Activation::Heaviside, 0.3, 1);
        Vec am = a.cwiseProduct(m);
        EXPECT_EQ(dot(pack(a), pack(b)), static_cast<int>(a.dot(b))) << n;
        EXPECT_EQ(dot(pack(am), pack(b)), static_cast<int>(am.dot(b))) << n;
        EXPECT_EQ(count_nonzero(pack(am)), static_cast<int>(m.sum())) << n;
    }
}

TEST(Bits, PackRejectsNonTernary) {
    Vec x(3);
    x << 1, 0.5f, -1;
    EXPECT_THROW(pack(x), ValueError);
}

TEST(Bits, HashSeparatesPatterns) {
    Rng rng(5);
    Vec a = rng.pattern(500, Activation::Sign, 0, 1);
    Vec b = a;
    b[17] = -b[17];
    EXPECT_EQ(hash_pattern(a), hash_pattern(Vec(a)));
    EXPECT_NE(hash_pattern(a), hash_pattern(b));
}

TEST(FlatMap, AgreesWithUnorderedMap) {
    // Random 64-bit keys (as the symbolic tables' hashed keys), small dense ones (as
    // symbol ids) and the free-slot marker 0 itself, through many doublings.
    Rng rng(11);
    FlatMap<int> flat;
    std::unordered_map<uint64_t, int> ref;
    std::vector<uint64_t> keys = {0, 1, 2, 3, ~0ULL};
    for (int i = 0; i < 20000; ++i) keys.push_back(rng.next());
    for (int i = 0; i < 3000; ++i) keys.push_back(static_cast<uint64_t>(i) << 40);
    for (std::size_t i = 0; i < keys.size(); ++i) {
        const int v = static_cast<int>(i);
        const auto [p, fresh] = flat.emplace(keys[i], v);
        const auto [it, rfresh] = ref.emplace(keys[i], v);
        ASSERT_EQ(fresh, rfresh) << i;
        ASSERT_EQ(*p, it->second) << i;
        if (i % 7 == 0) flat[keys[i]] = ref[keys[i]] = -v;  // overwrite through []
        ASSERT_EQ(flat.size(), ref.size());
    }
    for (const auto& [k, v] : ref) {
        const int* f = flat.find(k);
        ASSERT_NE(f, nullptr) << k;
        EXPECT_EQ(*f, v) << k;
    }
    for (int i = 0; i < 1000; ++i) {
        const uint64_t k = rng.next();
        EXPECT_EQ(flat.contains(k), ref.count(k) == 1);
    }
    FlatMap<int> copy = flat;  // restoring a frozen copy (clear_short_term)
    copy.emplace(12345, 1);
    EXPECT_EQ(copy.size(), flat.size() + (ref.count(12345) ? 0 : 1));
    flat.clear();
    EXPECT_EQ(flat.size(), 0u);
    EXPECT_FALSE(flat.contains(0));
    EXPECT_FALSE(flat.contains(keys[7]));
}

TEST(FlatMap, IntSetHoldsNegativeIds) {
    FlatIntSet s;
    std::unordered_set<int> ref;
    for (int v : {-4, -3, -1, 0, 1, 5, 1 << 24, (1 << 24) + 7, -1, 0, 5}) {
        EXPECT_EQ(s.insert(v), ref.insert(v).second) << v;
    }
    EXPECT_EQ(s.size(), ref.size());
    for (int v = -10; v < 10; ++v) EXPECT_EQ(s.contains(v), ref.count(v) == 1) << v;
    EXPECT_TRUE(s.contains((1 << 24) + 7));
}

TEST(IdSet, AgreesWithASetOnBothRangesAndTheMarkers) {
    IdSet s;
    std::unordered_set<int> ref;
    Rng rng(3);
    for (int k = 0; k < 20000; ++k) {
        const int r = static_cast<int>(rng.next() % 5);
        const int v = r == 0   ? -1 - static_cast<int>(rng.next() % 4)
                      : r == 1 ? static_cast<int>(rng.next() % 5000)
                      : r == 2 ? IdSet::kSplit - 1 - static_cast<int>(rng.next() % 200)
                               : IdSet::kSplit + static_cast<int>(rng.next() % 9000);
        ASSERT_EQ(s.insert(v), ref.insert(v).second) << v;
    }
    EXPECT_EQ(s.size(), ref.size());
    for (int v : {-5, -4, -3, -2, -1, 0, 1, 4999, 5000, IdSet::kSplit - 201, IdSet::kSplit - 1, IdSet::kSplit,
                  IdSet::kSplit + 8999, IdSet::kSplit + 9000, IdSet::kSplit + 100000})
        EXPECT_EQ(s.contains(v), ref.count(v) == 1) << v;
    for (int v = IdSet::kSplit; v < IdSet::kSplit + 9100; ++v) ASSERT_EQ(s.contains(v), ref.count(v) == 1) << v;
    const IdSet copy = s;
    s.clear();
    EXPECT_EQ(s.size(), 0u);
    for (int v : ref) ASSERT_FALSE(s.contains(v)) << v;
    EXPECT_EQ(copy.size(), ref.size());
}

TEST(Rng, SameSeedSamePatterns) {
    Rng r1(42), r2(42), r3(43);
    Vec a = r1.pattern(256, Activation::Sign, 0, 1);
    EXPECT_EQ(a, r2.pattern(256, Activation::Sign, 0, 1));
    EXPECT_NE(a, r3.pattern(256, Activation::Sign, 0, 1));
}

TEST(Rng, SparsePatternsHaveLambdaN) {
    Rng rng(1);
    Vec m = rng.pattern(1000, Activation::Heaviside, 0.1, 1);
    EXPECT_EQ(m.sum(), 100.0f);
}

TEST(Codebook, HadamardRowsAreOrthogonal) {
    Codebook cb(64, Activation::Sign, CodeKind::Hadamard, 0, 1);
    Rng rng(0);
    for (int i = 0; i < 63; ++i) cb.add("s" + std::to_string(i), rng);
    for (int i = 0; i < 63; ++i)
        for (int j = 0; j < i; ++j) EXPECT_EQ(cb.pattern(i).dot(cb.pattern(j)), 0.0f);
    EXPECT_THROW(cb.add("one-too-many", rng), ValueError);
}

TEST(Codebook, DecodesNoisyPatternToNearestSymbol) {
    Codebook cb(256, Activation::Sign, CodeKind::Random, 0, 1);
    Rng rng(9);
    for (int i = 0; i < 50; ++i) cb.add("s" + std::to_string(i), rng);
    Vec x = cb.pattern("s17");
    for (int i = 0; i < 60; ++i) x[i * 4] = -x[i * 4];
    auto [idx, sim] = cb.decode(x);
    EXPECT_EQ(cb.symbol(idx), "s17");
    EXPECT_NEAR(sim, 1.0 - 2.0 * 60 / 256, 1e-5);
    EXPECT_NEAR(cb.similarity(cb.index("s17"), x), sim, 1e-5);
    EXPECT_LT(std::abs(cb.similarity(cb.index("s3"), x)), 0.3f);
    EXPECT_EQ(cb.similarity(0, Vec::Zero(256)), 0.0f);
    EXPECT_THROW(cb.similarity(0, Vec::Zero(5)), ShapeError);
    EXPECT_THROW(cb.index("missing"), UnknownName);
}

TEST(Region, RejectsBadSpecsAndStates) {
    RegionSpec s;
    s.name = "r";
    s.size = 0;
    Network net;
    EXPECT_THROW(net.add_region(s), ValueError);
    s.size = 4;
    Region& r = net.region(net.add_region(s));
    Vec bad(4);
    bad << 1, -1, 0.5f, 1;
    EXPECT_THROW(r.set_output(bad), ValueError);
    EXPECT_THROW(r.set_output(Vec::Ones(5)), ShapeError);
    Vec nan = Vec::Ones(4);
    nan[2] = std::numeric_limits<float>::quiet_NaN();
    EXPECT_THROW(r.set_output(nan), ValueError);
}

namespace {

// A region of `size` sign units with the default spec, added to net.
Region& plain_region(Network& net, const std::string& name, int size) {
    RegionSpec s;
    s.name = name;
    s.size = size;
    return net.region(net.add_region(s));
}

// The ShapeError message fn throws ("" if it throws none).
template <class F>
std::string shape_error(F&& fn) {
    try {
        fn();
    } catch (const ShapeError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

// The size checks compose their message only when they fail: it must still name the
// region and both sizes.
TEST(Region, SizeErrorsNameTheRegion) {
    Network net;
    Region& r = plain_region(net, "drawer_state", 4);
    EXPECT_EQ(shape_error([&] { r.drive(Vec::Ones(4)); }), "");
    const std::string in = shape_error([&] { r.drive(Vec::Ones(7)); });
    EXPECT_NE(in.find("input to region 'drawer_state' has size 7, expected 4"), std::string::npos) << in;
    const std::string out = shape_error([&] { r.set_output(Vec::Ones(7)); });
    EXPECT_NE(out.find("output of region 'drawer_state' has size 7, expected 4"), std::string::npos) << out;
}

TEST(Region, UndrivenUnitsHoldTheirState) {
    Network net;
    Region& r = plain_region(net, "r", 6);
    Vec x(6);
    x << 1, -1, 1, -1, 1, -1;
    r.set_output(x);
    EXPECT_FALSE(r.cycle());
    EXPECT_EQ(r.output(), x);
    Vec mask = Vec::Zero(6);
    mask[0] = 1;
    r.drive(Vec::Constant(6, -5.0f), &mask);
    EXPECT_TRUE(r.cycle());
    Vec expect = x;
    expect[0] = -1;
    EXPECT_EQ(r.output(), expect);
}
