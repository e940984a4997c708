// The spectral route must compute what the dense route computes on the same codes.
#include "neuroceril/lockstep.hpp"
#include "neuroceril/network.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>

using namespace nc;

namespace {

Basis random_basis(int n, int blocks, uint64_t seed) {
    Rng rng(seed);
    std::vector<float> d(n);
    for (float& v : d) v = (rng.next() & 1) ? 1.0f : -1.0f;
    return Basis(n, blocks, d);
}

Spec random_spec(Rng& rng, int n, int nnz) {
    SpecAccum acc(n);
    for (int k = 0; k < nnz; ++k) acc.add(static_cast<int>(rng.next() % n), static_cast<float>(rng.uniform() * 8 - 4));
    return acc.take();
}

// Activation of x through two weight stores that hold the same terms with different
// index heads: the same coefficients with the same floats (bit for bit, since the links
// are followed in the same order), and the same overlapping terms.
void expect_same_activation(const SpectralWeights& a, const SpectralWeights& b, const Spec& x, int target, int q) {
    SpecAccum ya(target), yb(target);
    a.apply(x, ya);
    b.apply(x, yb);
    const Spec sa = ya.take(), sb = yb.take();
    ASSERT_EQ(sa.idx, sb.idx) << "query " << q;
    for (std::size_t k = 0; k < sa.nnz(); ++k)
        ASSERT_EQ(std::memcmp(&sa.val[k], &sb.val[k], sizeof(float)), 0) << "query " << q << " coefficient " << k;
    std::vector<int> oa, ob;
    a.overlapping(x, oa);
    b.overlapping(x, ob);
    ASSERT_EQ(oa, ob) << "query " << q;
}

// Two networks with the same orthogonal codes (same seed) whose connection `c` from
// space "a" (2 blocks) to space "b" uses `rep`; "ctx" holds block masks of "a".
struct Twin {
    Network net;
    Twin(Representation rep, bool autoassoc, bool flips = true) : net(21) {
        RegionSpec a{"a", 256};
        a.code = CodeKind::Orthogonal;
        a.blocks = 2;
        a.flips = flips;
        a.space = "A";
        net.add_region(a);
        RegionSpec b = a;
        b.name = "b";
        b.space = "B";
        b.blocks = 4;
        net.add_region(b);
        RegionSpec m{"ctx", 256, Activation::Heaviside};
        m.code = CodeKind::Orthogonal;
        m.blocks = 2;
        m.space = "M";
        net.add_region(m);
        ConnectionSpec c;
        c.name = "c";
        c.sources = {"a"};
        c.target = autoassoc ? "a" : "b";
        c.kind = autoassoc ? ConnKind::Auto : ConnKind::Hetero;
        c.representation = rep;
        net.add_connection(c);
        for (int k = 0; k < 40; ++k) net.region("a").codebook().add("p" + std::to_string(k), net.rng());
        for (int k = 0; k < 40; ++k) net.region("b").codebook().add("q" + std::to_string(k), net.rng());
        net.region("ctx").codebook().add("car", net.rng());
        net.region("ctx").codebook().add("cdr", net.rng());
    }
};

// Spectral regions of 4 blocks of 64 units with each activation: sign and tanh with
// sign flips (so every shortcut and fallback is exercised), heaviside without.
std::array<Region*, 3> three_activations(Network& net) {
    RegionSpec s{"s", 256, Activation::Sign};
    s.code = CodeKind::Orthogonal;
    s.blocks = 4;
    s.flips = true;
    Region* sign = &net.region(net.add_region(s));
    RegionSpec t = s;
    t.name = "t";
    t.activation = Activation::Tanh;
    Region* tanh = &net.region(net.add_region(t));
    RegionSpec h{"h", 256, Activation::Heaviside};
    h.code = CodeKind::Orthogonal;
    h.blocks = 4;
    Region* heav = &net.region(net.add_region(h));
    return {sign, tanh, heav};
}

}  // namespace

TEST(Spectrum, AnalyseAndSynthesiseAreInverseAndKeepInnerProducts) {
    const Basis b = random_basis(512, 4, 3);
    Rng rng(5);
    for (int t = 0; t < 20; ++t) {
        const Vec x = rng.pattern(512, Activation::Sign, 0, 1);
        const Vec y = rng.pattern(512, Activation::Sign, 0, 1);
        const Spec sx = b.analyse(x), sy = b.analyse(y);
        EXPECT_LT((b.synthesise(sx) - x).cwiseAbs().maxCoeff(), 1e-5f);
        EXPECT_NEAR(b.dot(sx, sy), x.dot(y), 1e-3);
        EXPECT_NEAR(b.norm2(sx), 512.0, 1e-3);
    }
    // A code row is +-1 on every unit and one coefficient (B) per block.
    const Spec row = b.row(7);
    EXPECT_EQ(row.nnz(), 4u);
    const Vec units = b.synthesise(row);
    EXPECT_EQ(units.cwiseAbs().minCoeff(), 1.0f);
    EXPECT_EQ(b.analyse(units), row);
}

TEST(Spectrum, BlockwiseActivationEqualsTheDenseActivation) {
    // Every activation, from spectra with a clear leading row (the exact shortcut) and
    // from mixtures (the dense fallback), must give the units the dense route gives.
    Network net(4);
    const auto [sign, tanh, heav] = three_activations(net);
    Rng rng(9);
    for (int trial = 0; trial < 200; ++trial) {
        for (Region* r : {sign, tanh, heav}) {
            Spec in = random_spec(rng, 256, 1 + static_cast<int>(rng.next() % 6));
            if (trial % 3 == 0 && !in.empty()) in.val[0] *= 100.0f;  // one leading row
            const Vec dense_in = r->basis()->synthesise(in);
            Vec want;
            r->activate_into(dense_in, want);
            const Vec got = r->basis()->synthesise(r->activate_spec(in));
            if (r->activation() == Activation::Tanh) {
                EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 1e-4f);
            } else {
                ASSERT_EQ(got, want) << r->name() << " trial " << trial;
            }
        }
    }
}

TEST(Spectrum, ActivationIntoAReusedSpecEqualsAFreshOne) {
    // The hot loop writes activations into buffers that still hold an earlier, larger
    // result: nothing of it may survive, for every activation and both shortcuts.
    Network net(4);
    const auto [sign, tanh, heav] = three_activations(net);
    Rng rng(11);
    std::map<const Region*, Spec> kept;
    for (Region* r : {sign, tanh, heav}) kept[r] = random_spec(rng, 256, 200);  // stale, dense
    Spec kept_target = random_spec(rng, 256, 200);
    for (int trial = 0; trial < 200; ++trial) {
        for (Region* r : {sign, tanh, heav}) {
            Spec in = random_spec(rng, 256, 1 + static_cast<int>(rng.next() % 6));
            if (trial % 3 == 0 && !in.empty()) in.val[0] *= 100.0f;
            r->activate_spec_into(in, kept[r]);
            ASSERT_EQ(kept[r], r->activate_spec(in)) << r->name() << " trial " << trial;
        }
        const Spec target = tanh->activate_spec(random_spec(rng, 256, 1 + static_cast<int>(rng.next() % 6)));
        tanh->target_preactivation_into(target, kept_target);
        ASSERT_EQ(kept_target, tanh->target_preactivation(target)) << "trial " << trial;
    }
}

TEST(Spectral, WeightsAgreeWithLowRankOnTheSameCodesUnderBlockMasks) {
    for (int variant = 0; variant < 4; ++variant) {
        const bool autoassoc = variant & 1, flips = variant & 2;
        Twin spec(Representation::Spectral, autoassoc, flips), low(Representation::LowRank, autoassoc, flips);
        ASSERT_TRUE(spec.net.connection("c").spectral());
        ASSERT_FALSE(low.net.connection("c").spectral());
        Rng pick(13);
        for (int k = 0; k < 60; ++k) {
            const std::string p = "p" + std::to_string(pick.next() % 40);
            const std::string q = (autoassoc ? "p" : "q") + std::to_string(pick.next() % 40);
            const int ctx = static_cast<int>(pick.next() % 3);  // none, car, cdr
            for (Twin* tw : {&spec, &low}) {
                Network& n = tw->net;
                n.region("a").set_output(n.region("a").codebook().pattern(p));
                Region& tgt = n.region(autoassoc ? "a" : "b");
                if (!autoassoc) tgt.set_output(tgt.codebook().pattern(q));
                Mask m;
                if (ctx) {
                    n.region("ctx").set_output(n.region("ctx").codebook().pattern(ctx == 1 ? "car" : "cdr"));
                    m = n.mask_of(n.region_index("ctx"));
                }
                n.connection("c").learn(ctx ? &m : nullptr, nullptr, false, false);
            }
        }
        const Mat Ws = spec.net.connection("c").weight_matrix(), Wl = low.net.connection("c").weight_matrix();
        EXPECT_LT((Ws - Wl).cwiseAbs().maxCoeff(), 1e-5f) << "auto=" << autoassoc;
        for (int k = 0; k < 40; ++k) {
            for (Twin* tw : {&spec, &low}) tw->net.region("a").set_output(tw->net.region("a").codebook().pattern("p" + std::to_string(k)));
            const Vec ys = spec.net.connection("c").compute(nullptr, nullptr);
            const Vec yl = low.net.connection("c").compute(nullptr, nullptr);
            EXPECT_LT((ys - yl).cwiseAbs().maxCoeff(), 1e-4f);
            for (Twin* tw : {&spec, &low}) {
                tw->net.connection("c").activate(nullptr, nullptr);
                tw->net.region(autoassoc ? "a" : "b").cycle();
            }
            EXPECT_EQ(spec.net.region(autoassoc ? "a" : "b").output(), low.net.region(autoassoc ? "a" : "b").output());
        }
    }
}

TEST(Spectral, ConvergeThatCyclesEndsWhereIteratingEnds) {
    // A recurring state ends the spectral converge early; its result must be the state
    // after all max_iters iterations, as the dense route computes them one by one.
    int cycled = 0;
    for (int iters : {7, 8, 50}) {
        Twin spec(Representation::Spectral, true), low(Representation::LowRank, true);
        Rng rng(17);
        for (int k = 0; k < 30; ++k) {
            for (Twin* tw : {&spec, &low}) {
                Region& a = tw->net.region("a");
                a.set_output(a.codebook().pattern("p" + std::to_string(k)));
                tw->net.connection("c").learn(nullptr, nullptr, false, false);
            }
        }
        for (int trial = 0; trial < 10; ++trial) {
            const Vec start = rng.pattern(256, Activation::Sign, 0, 1);  // a mixture: no attractor
            for (Twin* tw : {&spec, &low}) {
                tw->net.region("a").set_output(start);
                tw->net.connection("c").converge(iters);
            }
            EXPECT_EQ(spec.net.region("a").output(), low.net.region("a").output()) << iters << "/" << trial;
            EXPECT_EQ(spec.net.connection("c").converged(), low.net.connection("c").converged());
            cycled += !low.net.connection("c").converged();
        }
    }
    EXPECT_GT(cycled, 0) << "no start fell into a cycle: the shortcut went untested";
}

// Issue 39: converge's memo of recent results was keyed on version x 64 + max_iters, so
// converge(70) and, one learning event later (version + 1), converge(6) had one key, and
// the second returned the first one's end. Keyed on the pair, the second computes its
// own: the same as a network that never ran the first converge.
TEST(Spectral, ConvergeMemoTellsBudgetsAndWeightVersionsApart) {
    auto make = [] {
        auto net = std::make_unique<Network>(9);
        RegionSpec a{"a", 256};
        a.code = CodeKind::Orthogonal;
        a.blocks = 2;
        a.space = "A";
        net->add_region(a);
        ConnectionSpec c;
        c.name = "c";
        c.sources = {"a"};
        c.target = "a";
        c.kind = ConnKind::Auto;
        net->add_connection(c);
        Region& r = net->region("a");
        for (int k = 0; k < 8; ++k) {
            r.set_output(r.codebook().pattern(r.codebook().add("p" + std::to_string(k), net->rng())));
            net->connection("c").learn(nullptr, nullptr, false, false);
        }
        return net;
    };
    // A start near p0 that takes more than one iteration (so the memo keeps it).
    Vec start;
    {
        auto net = make();
        start = net->region("a").codebook().pattern("p0");
        Rng rng(3);
        for (int i = 0; i < 40; ++i) start[static_cast<int>(rng.next() % 256)] *= -1.0f;
    }
    auto learn_start = [&](Network& net) {
        net.region("a").set_output(start);
        const uint64_t v = net.connection("c").spectral_weights().version();
        net.connection("c").learn(nullptr, nullptr, false, false);
        ASSERT_EQ(net.connection("c").spectral_weights().version(), v + 1);  // one version step
    };
    auto memoised = make(), fresh = make();
    Connection& c = memoised->connection("c");
    memoised->region("a").set_output(start);
    ASSERT_GT(c.converge(70), 1);
    const Vec stale = memoised->region("a").output();
    EXPECT_EQ(stale, memoised->region("a").codebook().pattern("p0"));
    learn_start(*memoised);
    learn_start(*fresh);
    memoised->region("a").set_output(start);
    fresh->region("a").set_output(start);
    const int it = c.converge(6), want = fresh->connection("c").converge(6);
    const Vec end = fresh->region("a").output();
    ASSERT_NE(end, stale) << "the learning event left converge's end as it was: the test shows nothing";
    EXPECT_EQ(memoised->region("a").output(), end);
    EXPECT_EQ(it, want);
    EXPECT_EQ(c.converged(), fresh->connection("c").converged());
    // The same converge again (now from the memo): the same end.
    memoised->region("a").set_output(start);
    EXPECT_EQ(c.converge(6), want);
    EXPECT_EQ(memoised->region("a").output(), end);
}

TEST(Spectral, WithoutFlipsNoInputIsOneCoefficientPerBlock) {
    // sign(0) = +1 on every unit: row 0 of each block, which no code hands out.
    Network net(3);
    RegionSpec a{"a", 1 << 16, Activation::Sign};
    a.code = CodeKind::Orthogonal;
    a.blocks = 4;
    Region& r = net.region(net.add_region(a));
    r.codebook().add("x", net.rng());
    r.drive_spec(Spec{});
    r.cycle();
    EXPECT_EQ(r.output_spec(), r.basis()->row(0));
    EXPECT_EQ(r.codebook().decode(r.output_spec()).first, -1);  // no symbol
    EXPECT_EQ(r.output(), Vec::Ones(1 << 16));
}

TEST(Spectral, AFullSpaceRaisesCapacityErrorNamingIt) {
    Network net(1);
    RegionSpec a{"a", 16};
    a.code = CodeKind::Orthogonal;
    a.blocks = 2;  // 8 rows per block: 7 patterns (row 0 is never used)
    a.space = "tiny";
    net.add_region(a);
    for (int k = 0; k < 7; ++k) net.region("a").codebook().add("s" + std::to_string(k), net.rng());
    EXPECT_EQ(net.region("a").codebook().free_patterns(), 0);
    try {
        net.region("a").codebook().add("one-more", net.rng());
        FAIL() << "no CapacityError";
    } catch (const CapacityError& e) {
        EXPECT_NE(std::string(e.what()).find("pattern space 'tiny' is full"), std::string::npos);
    }
}

TEST(Spectral, RegionsOfOneSpaceShareTheirCodeBook) {
    Network net(2);
    RegionSpec a{"a", 64};
    a.code = CodeKind::Orthogonal;
    a.blocks = 2;
    a.space = "m";
    net.add_region(a);
    a.name = "b";
    net.add_region(a);
    net.region("a").codebook().add("x", net.rng());
    EXPECT_TRUE(net.region("b").codebook().contains("x"));
    a.name = "c";
    a.blocks = 4;
    EXPECT_THROW(net.add_region(a), ValueError);  // differs from its space
}

TEST(Lockstep, CatchesTheFirstRegionThatDecodesWrong) {
    // A neural printer whose memory of "world" is overwritten by "hello": the emulator
    // prints world where the network prints hello, and check mode stops right there.
    auto make = [](bool symbolic) {
        Network net(9, symbolic);
        RegionSpec c{"ctrl", 64, Activation::Sign};
        c.code = CodeKind::Hadamard;
        net.add_region(c);
        RegionSpec l{"lex", 64, Activation::Sign};
        l.code = CodeKind::Hadamard;
        net.add_region(l);
        net.add_region(RegionSpec{"gates", 4});
        for (const char* s : {"s0", "s1", "s2"}) net.region("ctrl").codebook().add(s, net.rng());
        for (const char* s : {"hello", "world"}) net.region("lex").codebook().add(s, net.rng());
        net.add_connection(ConnectionSpec{"next", {"ctrl"}, "ctrl"});
        net.add_connection(ConnectionSpec{"readout", {"ctrl"}, "gates"});
        net.add_connection(ConnectionSpec{"word", {"ctrl"}, "lex"});
        GateSpec g;
        g.name = "advance"; g.kind = GateKind::Activate; g.connection = "next"; g.always_open = true;
        net.add_gate(g);
        g.name = "say"; g.connection = "word"; g.always_open = false;
        net.add_gate(g);
        g = GateSpec{}; g.name = "print"; g.kind = GateKind::Print; g.region = "lex";
        net.add_gate(g);
        g = GateSpec{}; g.name = "halt"; g.kind = GateKind::Halt;
        net.add_gate(g);
        for (int i = 0; i < 4; ++i) {
            Vec p = -Vec::Ones(4);
            if (i == 0) p[1] = 1;
            if (i == 1) { p[1] = 1; p[2] = 1; }
            if (i == 2) { p[2] = 1; p[3] = 1; }
            net.region("gates").codebook().add("G" + std::to_string(i), p);
        }
        auto flash = [&](const std::string& conn, std::vector<std::string> keys, std::vector<std::string> tgts) {
            Connection& cn = net.connection(conn);
            std::vector<std::vector<int>> ids;
            std::vector<int> t;
            std::vector<Spec> X, Y;
            for (std::size_t k = 0; k < keys.size(); ++k) {
                const int kid = cn.sources()[0]->codebook().index(keys[k]);
                const int tid = cn.target().codebook().index(tgts[k]);
                ids.push_back({kid});
                t.push_back(tid);
                if (!symbolic) {
                    X.push_back(cn.sources()[0]->codebook().spec(kid));
                    if (cn.target().spectral()) {
                        Y.push_back(cn.target().codebook().spec(tid));
                    } else {
                        Spec y;
                        const Vec v = cn.target().codebook().pattern(tid);
                        for (int u = 0; u < v.size(); ++u) y.push(u, v[u]);
                        Y.push_back(y);
                    }
                }
            }
            if (symbolic) cn.sym_flash(ids, t, {});
            else cn.flash_spec(X, Y);
        };
        flash("next", {"s0", "s1"}, {"s1", "s2"});
        flash("readout", {"s0", "s1", "s2"}, {"G0", "G1", "G2"});
        flash("word", {"s0", "s1"}, {"hello", "world"});
        net.set_controller("gates", {"readout"});
        net.region("ctrl").set_state_id(0);
        if (!symbolic) net.region("ctrl").set_output_spec(net.region("ctrl").codebook().spec(0));
        return net;
    };
    {
        Network neural = make(false), emul = make(true);
        Lockstep clean(neural, emul, {"gates"});
        const LockstepResult r = clean.run(10);
        EXPECT_FALSE(r.mismatch.has_value());
        EXPECT_EQ(r.reason, StopReason::Halted);
        ASSERT_EQ(r.outputs.size(), 2u);
        EXPECT_EQ(r.outputs[1].symbol, "world");
    }
    Network neural = make(false), emul = make(true);
    // Corrupt the neural memory: s1 now says hello.
    Region& ctrl = neural.region("ctrl");
    Region& lex = neural.region("lex");
    ctrl.set_output_spec(ctrl.codebook().spec(1));
    lex.set_output_spec(lex.codebook().spec(lex.codebook().index("hello")));
    neural.connection("word").learn(nullptr, nullptr, false, false);
    ctrl.set_output_spec(ctrl.codebook().spec(0));
    Lockstep check(neural, emul, {"gates"});
    const LockstepResult r = check.run(10);
    ASSERT_TRUE(r.mismatch.has_value());
    EXPECT_EQ(r.mismatch->timestep, 2);
    EXPECT_EQ(r.mismatch->region, "lex");
    EXPECT_EQ(r.mismatch->neural, "hello");
    EXPECT_EQ(r.mismatch->emulated, "world");
}

// Both kinds of accumulator (the dense scratch, and the table of a region above
// kDenseLimit entries, which grows as a sum touches more) give the exact sum, in order,
// zeros dropped, and are empty after take.
TEST(SpecAccum, DenseAndHashedSumsAreExactAndOrdered) {
    for (int n : {1 << 12, SpecAccum::kDenseLimit * 16}) {
        SpecAccum acc(n);
        Rng rng(5);
        for (int round = 0; round < 3; ++round) {
            std::map<int, float> want;
            const int distinct = round == 0 ? 5 : 3000;  // 3000: past several grows
            std::vector<int> keys;
            for (int k = 0; k < distinct; ++k) keys.push_back(static_cast<int>(rng.next() % n));
            for (int k = 0; k < 4 * distinct; ++k) {
                const int i = keys[rng.next() % keys.size()];
                const float v = static_cast<float>(static_cast<int>(rng.next() % 9) - 4);
                acc.add(i, v);
                want[i] += v;
            }
            acc.add(keys[0], -want[keys[0]]);  // one entry cancels exactly
            want[keys[0]] = 0.0f;
            const Spec got = acc.take();
            std::vector<std::pair<int, float>> expect;
            for (const auto& [i, v] : want)
                if (v != 0.0f) expect.emplace_back(i, v);
            ASSERT_EQ(got.nnz(), expect.size()) << "n=" << n << " round " << round;
            for (std::size_t k = 0; k < expect.size(); ++k) {
                EXPECT_EQ(got.idx[k], expect[k].first);
                EXPECT_EQ(got.val[k], expect[k].second);
            }
            EXPECT_TRUE(acc.empty());
        }
    }
}

TEST(SpectralWeights, HugeSourcesIndexTheirTermsSparsely) {
    // Past kDenseHeads source coefficients (a namespace space of millions of units) the
    // index heads live in a hash map: activation and the overlap query (which the
    // separated layout's short-term updates use) must find the same terms through it.
    const int n = (1 << 22) + 64;
    SourceLayout src;
    src.parts.push_back({0, n, 1});
    src.size = n;
    SpectralWeights w(src, 8, 1, 0, false);
    Spec x1, x2, u1, u2;
    x1.push(3, 1.0f);
    x1.push(n - 5, 1.0f);
    x2.push(n - 5, 1.0f);
    x2.push(n - 1, 2.0f);
    u1.push(1, 1.0f);
    u2.push(2, 1.0f);
    w.add(x1, u1);
    w.add(x2, u2);
    std::vector<int> near;
    Spec q;
    q.push(n - 5, 1.0f);
    w.overlapping(q, near);
    std::sort(near.begin(), near.end());
    EXPECT_EQ(near, (std::vector<int>{0, 1}));
    Spec only_first;
    only_first.push(3, 1.0f);
    w.overlapping(only_first, near);
    EXPECT_EQ(near, (std::vector<int>{0}));
    SpecAccum y(8);
    w.apply(only_first, y);
    const Spec out = y.take();
    ASSERT_EQ(out.nnz(), 1u);
    EXPECT_EQ(out.idx[0], 1);
    EXPECT_FLOAT_EQ(out.val[0], 1.0f);
}

TEST(Network, AGuardedRegionThatLeavesItsCodeBookStopsTheStep) {
    // A stack pointer as the machine keeps it: a chain s0 -> s1 -> s2 of a Hadamard
    // region, pushed every timestep. The third push has no successor to reach; the guard
    // names that timestep and the region, in both modes, where unguarded the network
    // would go on with a state that is no symbol.
    for (const bool symbolic : {false, true}) {
        Network net(3, symbolic);
        RegionSpec s{"stk", 8, Activation::Sign};
        s.code = CodeKind::Hadamard;
        net.add_region(s);
        for (const char* name : {"s0", "s1", "s2"}) net.region("stk").codebook().add(name, net.rng());
        net.add_connection(ConnectionSpec{"push", {"stk"}, "stk"});
        GateSpec g;
        g.name = "push"; g.kind = GateKind::Activate; g.connection = "push"; g.always_open = true;
        net.add_gate(g);
        Connection& push = net.connection("push");
        const Codebook& cb = net.region("stk").codebook();
        if (symbolic) {
            push.sym_flash({{0}, {1}}, {1, 2}, {});
            net.region("stk").set_state_id(0);
        } else {
            push.flash_spec({cb.spec(0), cb.spec(1)}, {cb.spec(1), cb.spec(2)});
            net.region("stk").set_output_spec(cb.spec(0));
        }
        EXPECT_THROW(net.guard("nowhere", "x"), UnknownName);
        EXPECT_THROW(net.guard("stk", ""), ValueError);
        net.guard("stk", "stack overflow: 2 frames");
        EXPECT_FALSE(net.step());
        EXPECT_FALSE(net.step());
        try {
            net.step();
            ADD_FAILURE() << "a push from the top went on (symbolic " << symbolic << ")";
        } catch (const CapacityError& e) {
            EXPECT_EQ(e.timestep, 2);
            EXPECT_EQ(e.region, "stk");
            EXPECT_NE(std::string(e.what()).find("stack overflow: 2 frames"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("timestep 2"), std::string::npos) << e.what();
        }
    }
}

TEST(HeadTable, AgreesWithAMapAndGrowsWithWhatItHolds) {
    // Keys as a namespace space has them (shuffled rows q in each of 8 blocks of 2^21,
    // so neighbours hash apart), key 0, the largest, and rewrites of existing keys.
    const int block = 1 << 21;
    HeadTable t;
    EXPECT_EQ(t.get(0), -1);
    EXPECT_EQ(t.get(8 * block - 1), -1);
    std::map<int, int> want;
    Rng rng(12);
    std::vector<int> keys = {0, 8 * block - 1, block, block - 1};
    for (int r = 0; r < 3000; ++r) {
        const int q = 1 + static_cast<int>(rng.next() % (block - 1));
        for (int b = 0; b < 8; ++b) keys.push_back(b * block + q);
    }
    for (int r = 0; r < 40000; ++r) {
        const int k = keys[rng.next() % keys.size()];
        const int v = static_cast<int>(rng.next() % 100000);
        t.set(k, v);
        want[k] = v;
        if (r % 997 == 0) ASSERT_EQ(t.get(k), v);
    }
    EXPECT_EQ(t.size(), want.size());
    for (const auto& [k, v] : want) ASSERT_EQ(t.get(k), v) << "key " << k;
    int absent = 0;
    for (int r = 0; r < 20000; ++r) {
        const int k = static_cast<int>(rng.next() % (8 * block));
        if (!want.count(k)) {
            ++absent;
            ASSERT_EQ(t.get(k), -1) << "key " << k;
        }
    }
    EXPECT_GT(absent, 19000);
    // At most half full, at least a quarter: 8-byte slots, growing with the keys.
    EXPECT_LE(t.bytes(), want.size() * 4 * 8);
    EXPECT_GE(t.bytes(), want.size() * 2 * 8);
    HeadTable copy = t;  // weights are copied when a connection freezes its long term
    const auto [k0, v0] = *want.rbegin();
    t.set(k0, v0 + 1);
    EXPECT_EQ(t.get(k0), v0 + 1);
    EXPECT_EQ(copy.get(k0), v0);
    t.clear();
    EXPECT_EQ(t.size(), 0u);
    EXPECT_EQ(t.get(k0), -1);
}

TEST(HeadTable, KeepsARunOfKeysInFewCacheLines) {
    // A code pattern's heads are a run of consecutive head keys (row q of each of M
    // blocks, pattern-major): reading them must cost about one cache line per 8, as
    // a table that hashed every key apart would spend one line per key.
    const int blocks = 600, patterns = 3000;
    HeadTable t;
    Rng rng(9);
    std::vector<int> rows;
    for (int p = 0; p < patterns; ++p) rows.push_back(static_cast<int>(rng.next() % 40000));
    for (int q : rows)
        for (int b = 0; b < blocks; ++b) t.set(q * blocks + b, b);
    std::size_t lines = 0;
    for (int p = 0; p < 50; ++p) {
        std::vector<long> seen;
        for (int b = 0; b < blocks; ++b) {
            const long s = t.slot(rows[p] * blocks + b);
            ASSERT_GE(s, 0);
            seen.push_back(s / 8);  // 8-byte slots, 64-byte lines
        }
        std::sort(seen.begin(), seen.end());
        lines += static_cast<std::size_t>(std::unique(seen.begin(), seen.end()) - seen.begin());
    }
    EXPECT_LE(lines, 50u * blocks / 8 * 5 / 4);  // one line per 8 keys, and some probing
}

TEST(HeadTable, TurnsIntoPagesWhenKeysFillWholePatterns) {
    // Terms whose sources are whole namespace patterns write a run of heads each (here
    // 200 of a pattern's 512 keys): past kDecideAt keys the table becomes a page per
    // pattern, and must keep every value, find no others, take rewrites and new
    // patterns, and copy independently, in less memory than the table held.
    const int bits = 9, run = 1 << bits;
    HeadTable t(bits);
    std::map<int, int> want;
    Rng rng(21);
    std::vector<int> rows;
    for (int p = 0; p < 600; ++p) rows.push_back(static_cast<int>(rng.next() % 32768));
    std::size_t table_bytes = 0;
    for (int q : rows) {
        for (int j = 0; j < 200; ++j) {
            const int k = q * run + static_cast<int>(rng.next() % run);
            const int v = static_cast<int>(rng.next() % 1000000);
            t.set(k, v);
            want[k] = v;
        }
        if (!t.paged()) table_bytes = t.bytes();
    }
    ASSERT_TRUE(t.paged());
    EXPECT_EQ(t.size(), want.size());
    for (const auto& [k, v] : want) ASSERT_EQ(t.get(k), v) << "key " << k;
    int absent = 0;
    for (int r = 0; r < 20000; ++r) {
        // Other keys of written patterns, keys of others, and past the directory's end.
        const int k = r % 3 == 0 ? rows[rng.next() % rows.size()] * run + static_cast<int>(rng.next() % run)
                    : r % 3 == 1 ? static_cast<int>(rng.next() % (32768 * run))
                                 : 32768 * run + static_cast<int>(rng.next() % 100000);
        if (!want.count(k)) {
            ++absent;
            ASSERT_EQ(t.get(k), -1) << "key " << k;
        }
    }
    EXPECT_GT(absent, 15000);
    // About 600 pages of 2 KB, where the table at kDecideAt keys already held 32 KB and
    // would hold about 16 bytes for each of the ~100,000 keys.
    EXPECT_LT(t.bytes(), want.size() * 16);
    EXPECT_GT(t.bytes(), table_bytes);
    HeadTable copy = t;
    const auto [k0, v0] = *want.begin();
    t.set(k0, v0 + 1);
    t.set(7 * run + 3, 5);  // a new pattern after paging
    EXPECT_EQ(t.get(k0), v0 + 1);
    EXPECT_EQ(copy.get(k0), v0);
    EXPECT_EQ(t.get(7 * run + 3), 5);
    EXPECT_EQ(copy.get(7 * run + 3), want.count(7 * run + 3) ? want[7 * run + 3] : -1);
    t.clear();
    EXPECT_FALSE(t.paged());
    EXPECT_EQ(t.get(k0), -1);
}

TEST(HeadTable, KeepsSparseKeysInTheTable) {
    // Bindings write one coefficient of a pattern each: a page per pattern would hold
    // one head in 512, so these keys must stay in the table.
    const int bits = 9, run = 1 << bits;
    HeadTable t(bits), never(0);
    Rng rng(22);
    std::map<int, int> want;
    for (int p = 0; p < 20000; ++p) {
        const int k = static_cast<int>(rng.next() % 32768) * run + static_cast<int>(rng.next() % 3);
        t.set(k, p);
        never.set(k, p);
        want[k] = p;
    }
    EXPECT_FALSE(t.paged());
    EXPECT_FALSE(never.paged());
    EXPECT_EQ(t.size(), want.size());
    for (const auto& [k, v] : want) {
        ASSERT_EQ(t.get(k), v);
        ASSERT_EQ(never.get(k), v);
    }
    EXPECT_LE(t.bytes(), want.size() * 4 * 8);
}

TEST(SpecStore, KeepsEveryTermAsWrittenThroughGrowthAndRelocation) {
    // Terms end to end in doubling chunks; a term that outgrows its room moves, and no
    // other term may change; a copy (a frozen long term) is independent.
    SpecStore store;
    Rng rng(17);
    std::vector<SpecStore::Ref> refs;
    std::vector<Spec> want;
    for (int t = 0; t < 2000; ++t) {
        // Mostly short terms, now and then one longer than a whole chunk.
        const int most = t % 97 == 0 ? 70000 : 40;
        const Spec s = random_spec(rng, 1 << 20, 1 + static_cast<int>(rng.next() % most));
        refs.push_back(store.add(s, s.nnz()));
        want.push_back(s);
        if (t % 3 == 0) {  // a merge: the term's target changes size
            const int k = static_cast<int>(rng.next() % refs.size());
            const Spec r = random_spec(rng, 1 << 20, 1 + static_cast<int>(rng.next() % 80));
            store.set(refs[k], r);
            want[k] = r;
        }
    }
    const SpecStore copy = store;
    const std::vector<SpecStore::Ref> copy_refs = refs;
    for (std::size_t k = 0; k < refs.size(); ++k) {
        ASSERT_EQ(store.get(refs[k]), want[k]) << "term " << k;
        ASSERT_TRUE(store.equals(refs[k], want[k]));
    }
    Spec other = want[1];
    other.val[0] += 1.0f;
    EXPECT_FALSE(store.equals(refs[1], other));
    store.set(refs[0], other);
    EXPECT_EQ(copy.get(copy_refs[0]), want[0]);
    EXPECT_EQ(store.get(refs[0]), other);
}

TEST(SpectralWeights, SourcesOfSeveralPartsFindTheirTerms) {
    // Heads are kept in pattern-major order part by part (offsets, block sizes and block
    // counts differ): activation must equal the sum over terms computed directly.
    SourceLayout src;
    src.parts.push_back({0, 64 * 16, 16});
    src.parts.push_back({64 * 16, 3 * 256, 256});
    src.parts.push_back({64 * 16 + 3 * 256, 5, 1});
    src.size = 64 * 16 + 3 * 256 + 5;
    const int target = 40;
    SpectralWeights w(src, target, 8, 3, false);
    Rng rng(23);
    for (int t = 0; t < 300; ++t) w.add(random_spec(rng, src.size, 1 + static_cast<int>(rng.next() % 6)),
                                        random_spec(rng, target, 1 + static_cast<int>(rng.next() % 5)));
    const auto terms = w.terms();
    for (int q = 0; q < 200; ++q) {
        const Spec x = random_spec(rng, src.size, 1 + static_cast<int>(rng.next() % 30));
        std::vector<double> want(target, 0.0);
        for (const auto& [tx, tu] : terms) {
            const double z = src.dot(x, tx);
            for (std::size_t k = 0; k < tu.nnz(); ++k) want[tu.idx[k]] += z * tu.val[k];
        }
        SpecAccum y(target);
        w.apply(x, y);
        const Spec got = y.take();
        std::vector<double> dense(target, 0.0);
        for (std::size_t k = 0; k < got.nnz(); ++k) dense[got.idx[k]] = got.val[k];
        for (int i = 0; i < target; ++i)
            ASSERT_NEAR(dense[i], want[i], 1e-3 * (1.0 + std::abs(want[i]))) << "query " << q << " unit " << i;
    }
}

TEST(SpectralWeights, HashedHeadsGiveTheDenseHeadsResultsBitForBit) {
    // The same terms over a source of kDenseHeads coefficients (dense heads) and over
    // a larger one (hashed heads): same links in the same order, so activation must
    // add up the same floats in the same order and agree exactly, not just closely.
    const int n_dense = 1 << 22, n_hashed = (1 << 22) + (1 << 20), block = 1 << 19, target = 64;
    SourceLayout sd, sp;
    sd.parts.push_back({0, n_dense, block});
    sd.size = n_dense;
    sp.parts.push_back({0, n_hashed, block});
    sp.size = n_hashed;
    SpectralWeights wd(sd, target, 8, 3, false), wp(sp, target, 8, 3, false);
    Rng rng(31);
    auto source = [&]() {
        SpecAccum acc(n_dense);
        const int k = 1 + static_cast<int>(rng.next() % 6);
        for (int j = 0; j < k; ++j) {
            // Mostly low rows of a block (across the first page edge), sometimes anywhere.
            const int i = rng.next() % 5 == 0 ? static_cast<int>(rng.next() % n_dense)
                                              : static_cast<int>(rng.next() % 8) * block +
                                                    static_cast<int>(rng.next() % 700);
            acc.add(i, static_cast<float>(rng.uniform() * 4 - 2));
        }
        return acc.take();
    };
    std::vector<Spec> xs;
    for (int t = 0; t < 400; ++t) {
        // Every fourth update repeats an earlier source, so terms merge as well.
        const Spec x = (t % 4 == 3) ? xs[rng.next() % xs.size()] : source();
        const Spec u = random_spec(rng, target, 1 + static_cast<int>(rng.next() % 5));
        xs.push_back(x);
        wd.add(x, u);
        wp.add(x, u);
        if (t % 100 == 50) {
            wd.scale(0.75f);
            wp.scale(0.75f);
        }
    }
    ASSERT_EQ(wd.rank(), wp.rank());
    for (int q = 0; q < 300; ++q) {
        const Spec x = q % 2 ? xs[rng.next() % xs.size()] : source();
        expect_same_activation(wd, wp, x, target, q);
        if (HasFatalFailure()) return;
    }
    // The hashed heads hold what was written, far less than a dense vector of n_hashed.
    EXPECT_LT(wp.bytes(), wd.bytes() / 4);
}

TEST(SpectralWeights, PagedHeadsGiveTheDenseHeadsResultsBitForBit) {
    // A namespace space of 512 blocks (names) whose terms' sources are whole patterns
    // (row q of most blocks): its hashed heads turn into pages. The same terms over a
    // source of 128 such blocks (dense heads) must give the same floats in the same
    // order, for sources within the first 128 blocks.
    const int block = 1 << 15, target = 64;
    SourceLayout sd, sp;
    sd.parts.push_back({0, 128 * block, block});
    sd.size = 128 * block;
    sp.parts.push_back({0, 512 * block, block});
    sp.size = 512 * block;
    SpectralWeights wd(sd, target, 8, 3, false), wp(sp, target, 8, 3, false);
    Rng rng(33);
    auto pattern = [&](int q, int blocks) {
        SpecAccum acc(sd.size);
        for (int j = 0; j < blocks; ++j)
            acc.add(static_cast<int>(rng.next() % 128) * block + q, static_cast<float>(rng.uniform() * 4 - 2));
        return acc.take();
    };
    std::vector<Spec> xs;
    for (int t = 0; t < 120; ++t) {
        const Spec x = t % 5 == 4 ? xs[rng.next() % xs.size()] : pattern(static_cast<int>(rng.next() % block), 100);
        const Spec u = random_spec(rng, target, 1 + static_cast<int>(rng.next() % 5));
        xs.push_back(x);
        wd.add(x, u);
        wp.add(x, u);
        if (t == 60) {
            wd.scale(0.5f);
            wp.scale(0.5f);
        }
    }
    EXPECT_FALSE(wd.heads_paged());
    ASSERT_TRUE(wp.heads_paged());
    ASSERT_EQ(wd.rank(), wp.rank());
    for (int q = 0; q < 300; ++q) {
        Spec x = q % 3 ? xs[rng.next() % xs.size()] : pattern(static_cast<int>(rng.next() % block), 1 + q % 50);
        if (q % 7 == 0) x = axpy(x, xs[rng.next() % xs.size()], 0.5f);  // overlaps two terms
        expect_same_activation(wd, wp, x, target, q);
        if (HasFatalFailure()) return;
        Spec oa, ob;
        const bool one_a = wd.apply_one_term(x, oa), one_b = wp.apply_one_term(x, ob);
        ASSERT_EQ(one_a, one_b) << "query " << q;
        ASSERT_EQ(oa.idx, ob.idx);
        ASSERT_EQ(oa.val, ob.val);
    }
}

TEST(SpectralWeights, OneTermShortcutGivesTheAccumulatedSumExactly) {
    // apply_one_term skips the accumulator when x overlaps a single term; its output must
    // be the very floats that apply followed by take_into gives, and it must refuse
    // (leaving its output alone) whenever x overlaps several terms or a diagonal applies.
    for (bool hashed_target : {false, true}) {
        const int n = 256, target = hashed_target ? SpecAccum::kDenseLimit * 2 : 128;
        SourceLayout src;
        src.parts.push_back({0, n, 16});
        src.size = n;
        SpectralWeights w(src, target, 8, 3, false);
        Rng rng(hashed_target ? 5 : 4);
        std::vector<Spec> keys;
        for (int k = 0; k < 24; ++k) {
            // Disjoint keys, and a few that share a coefficient with another.
            Spec x;
            x.push(10 * k, 16.0f);
            if (k % 6 == 5) x.push(10 * (k - 1) + 1, -16.0f);
            keys.push_back(x);
            w.add(x, random_spec(rng, target, 1 + static_cast<int>(rng.next() % 40)));
            if (k % 7 == 3) w.scale(0.75f);  // weight decay changes scale_, not the terms
        }
        w.add(keys[0], random_spec(rng, target, 30));  // merged into term 0
        int shortcuts = 0, refusals = 0;
        std::vector<Spec> queries = keys;
        for (int k = 0; k < 40; ++k) queries.push_back(random_spec(rng, n, 1 + static_cast<int>(rng.next() % 3)));
        Spec overlapping;  // two terms at once
        overlapping.push(10, 16.0f);
        overlapping.push(20, 16.0f);
        queries.push_back(overlapping);
        for (const Spec& x : queries) {
            SpecAccum acc(target);
            w.apply(x, acc);
            Spec want;
            acc.take_into(want);
            Spec got;
            got.push(7, 7.0f);  // must be replaced, or left alone on a refusal
            if (w.apply_one_term(x, got)) {
                ++shortcuts;
                EXPECT_EQ(got.idx, want.idx);
                ASSERT_EQ(got.val.size(), want.val.size());
                for (std::size_t i = 0; i < want.nnz(); ++i)
                    EXPECT_EQ(std::memcmp(&got.val[i], &want.val[i], sizeof(float)), 0) << i;
            } else {
                ++refusals;
                EXPECT_EQ(got.idx, std::vector<int>{7});
            }
        }
        EXPECT_GT(shortcuts, 20);
        EXPECT_GT(refusals, 0);
    }
    // An auto connection's diagonal correction is a second sum: always refused.
    SourceLayout src;
    src.parts.push_back({0, 64, 64});
    src.size = 64;
    SpectralWeights a(src, 64, 64, 6, true);
    Spec x;
    x.push(3, 64.0f);
    a.add(x, x);
    Spec out;
    EXPECT_FALSE(a.apply_one_term(x, out));
}
