#include "neuroceril/lockstep.hpp"
#include "neuroceril/network.hpp"

#include <gtest/gtest.h>

using namespace nc;

// One learning event per pattern; the sequential delta rule holds every attractor
// exactly at K = N/32 (at N/16 about 1% of attractors lose a unit: see the benchmark's
// capacity curve).
TEST(Network, StoresAndRecallsAttractorsFromNoisyCues) {
    const int N = 2048, K = N / 32;
    Network net(123);
    net.add_region(RegionSpec{"mem", N});
    ConnectionSpec c;
    c.name = "mem_auto";
    c.sources = {"mem"};
    c.target = "mem";
    c.kind = ConnKind::Auto;
    net.add_connection(c);
    std::vector<Vec> pats;
    for (int k = 0; k < K; ++k) {
        pats.push_back(net.rng().pattern(N, Activation::Sign, 0, 1));
        net.region("mem").set_output(pats.back());
        net.connection("mem_auto").learn(nullptr, nullptr, false, false);
    }
    EXPECT_FALSE(net.connection("mem_auto").weights().is_dense());
    Rng flips(7);
    for (int k = 0; k < K; ++k) {
        Vec cue = pats[k];
        for (int i = 0; i < N / 10; ++i) {
            const int u = static_cast<int>(flips.next() % N);
            cue[u] = -pats[k][u];
        }
        net.region("mem").set_output(cue);
        net.connection("mem_auto").converge(50);
        ASSERT_EQ(net.region("mem").output(), pats[k]) << "attractor " << k;
        EXPECT_EQ(net.connection("mem_auto").pattern_id(net.region("mem").output()), k);
    }
}

// The batch (least-squares) form stores K = N/16 attractors with exact recall.
TEST(Network, FlashedAttractorsRecallExactlyAtNOver16) {
    const int N = 2048, K = N / 16;
    Network net(321);
    net.add_region(RegionSpec{"mem", N});
    ConnectionSpec c;
    c.name = "mem_auto";
    c.sources = {"mem"};
    c.target = "mem";
    c.kind = ConnKind::Auto;
    net.add_connection(c);
    Mat P(N, K);
    for (int k = 0; k < K; ++k) P.col(k) = net.rng().pattern(N, Activation::Sign, 0, 1);
    net.connection("mem_auto").flash(P, P);
    Rng flips(8);
    for (int k = 0; k < K; ++k) {
        Vec cue = P.col(k);
        for (int i = 0; i < N / 10; ++i) {
            const int u = static_cast<int>(flips.next() % N);
            cue[u] = -P(u, k);
        }
        net.region("mem").set_output(cue);
        net.connection("mem_auto").converge(50);
        ASSERT_EQ(net.region("mem").output(), Vec(P.col(k))) << "attractor " << k;
    }
}

TEST(Network, ContextSelectsTheTransition) {
    const int N = 2000, P = 16;
    Network net(5);
    net.add_region(RegionSpec{"mem", N});
    net.add_region(RegionSpec{"ctx", N, Activation::Heaviside, 0.25});
    ConnectionSpec c;
    c.name = "next";
    c.sources = {"mem"};
    c.target = "mem";
    net.add_connection(c);
    Region& mem = net.region("mem");
    Region& ctx = net.region("ctx");
    Rng& rng = net.rng();
    const Vec car = rng.pattern(N, Activation::Heaviside, 0.25, 1);
    const Vec cdr = rng.pattern(N, Activation::Heaviside, 0.25, 1);
    std::vector<Vec> src, a, b;
    for (int k = 0; k < P; ++k) {
        src.push_back(rng.pattern(N, Activation::Sign, 0, 1));
        a.push_back(rng.pattern(N, Activation::Sign, 0, 1));
        b.push_back(rng.pattern(N, Activation::Sign, 0, 1));
        for (int which = 0; which < 2; ++which) {
            mem.set_output(src[k]);
            mem.set_stash(which == 0 ? a[k] : b[k]);
            ctx.set_output(which == 0 ? car : cdr);
            Mask m = Mask::from_state(ctx.output());
            net.connection("next").learn(&m, nullptr, false, true);
        }
    }
    for (int k = 0; k < P; ++k) {
        for (int which = 0; which < 2; ++which) {
            mem.set_output(src[k]);
            ctx.set_output(which == 0 ? car : cdr);
            Mask m = Mask::from_state(ctx.output());
            net.connection("next").activate(&m, nullptr);
            mem.cycle();
            ASSERT_EQ(mem.output(), which == 0 ? a[k] : b[k]) << "pair " << k << " context " << which;
        }
    }
}

namespace {

// A four-state controller that prints "hello" then "world" and halts, built by
// flashing its transitions and its gate readout.
Network make_printer() {
    Network net(9);
    net.add_region(RegionSpec{"ctrl", 64, Activation::Sign, 0.1, 0.5, 0.9999, 1.0, CodeKind::Hadamard});
    net.add_region(RegionSpec{"lex", 128});
    net.add_region(RegionSpec{"gates", 8});
    for (const char* s : {"hello", "world"}) net.region("lex").codebook().add(s, net.rng());
    for (int i = 0; i < 6; ++i) net.region("ctrl").codebook().add("s" + std::to_string(i), net.rng());
    net.add_connection(ConnectionSpec{"ctrl_next", {"ctrl"}, "ctrl"});
    net.add_connection(ConnectionSpec{"readout", {"ctrl"}, "gates"});
    GateSpec g;
    g.name = "advance"; g.kind = GateKind::Activate; g.connection = "ctrl_next"; g.always_open = true;
    net.add_gate(g);
    g = GateSpec{}; g.name = "say_hello"; g.kind = GateKind::Bias; g.region = "lex"; g.symbol = "hello";
    net.add_gate(g);
    g.name = "say_world"; g.symbol = "world";
    net.add_gate(g);
    g = GateSpec{}; g.name = "print"; g.kind = GateKind::Print; g.region = "lex";
    net.add_gate(g);
    g = GateSpec{}; g.name = "halt"; g.kind = GateKind::Halt;
    net.add_gate(g);
    const std::vector<std::vector<int>> program = {{1}, {3}, {2}, {3}, {4}};
    Mat X(64, 5), Xn(64, 5), G = Mat::Constant(8, 5, -1.0f);
    const Codebook& cb = net.region("ctrl").codebook();
    for (int s = 0; s < 5; ++s) {
        X.col(s) = cb.pattern(s);
        Xn.col(s) = cb.pattern(s + 1);
        for (int gate : program[s]) G(gate, s) = 1.0f;
    }
    net.connection("ctrl_next").flash(X, Xn);
    net.connection("readout").flash(X, G);
    net.set_controller("gates", {"readout"});
    net.region("ctrl").set_output(cb.pattern(0));
    return net;
}

}  // namespace

TEST(Network, ControllerRunsAGateSequenceInsideRun) {
    Network net = make_printer();
    RunResult r = net.run(100);
    EXPECT_EQ(r.reason, StopReason::Halted);
    EXPECT_EQ(r.steps, 5);
    ASSERT_EQ(r.outputs.size(), 2u);
    EXPECT_EQ(r.outputs[0].symbol, "hello");
    EXPECT_EQ(r.outputs[1].symbol, "world");
    EXPECT_EQ(r.outputs[0].t, 1);
    EXPECT_EQ(net.gate_counts()[net.gate_index("print")], 2);
    EXPECT_EQ(net.gate_counts()[net.gate_index("advance")], 5);
}

TEST(Network, ReadStopsBeforeTheStepWhenInputRunsOut) {
    Network net(2);
    net.add_region(RegionSpec{"lex", 64});
    net.region("lex").codebook().add("a", net.rng());
    GateSpec r;
    r.name = "read"; r.kind = GateKind::Read; r.region = "lex"; r.always_open = true;
    net.add_gate(r);
    GateSpec p;
    p.name = "print"; p.kind = GateKind::Print; p.region = "lex"; p.always_open = true;
    net.add_gate(p);
    RunResult res = net.run(10, {"a", "a"});
    EXPECT_EQ(res.reason, StopReason::InputExhausted);
    EXPECT_EQ(res.steps, 2);
    EXPECT_EQ(res.outputs.size(), 2u);
    EXPECT_THROW(net.run(10, {"zzz"}), UnknownName);
}

TEST(Network, ErrorsNameWhatIsWrong) {
    Network net(1);
    net.add_region(RegionSpec{"a", 10});
    net.add_region(RegionSpec{"b", 20});
    net.add_region(RegionSpec{"sctx", 10});
    net.add_region(RegionSpec{"hctx", 12, Activation::Heaviside, 0.2});
    EXPECT_THROW(net.add_region(RegionSpec{"a", 10}), ValueError);
    EXPECT_THROW(net.add_connection(ConnectionSpec{"x", {"nope"}, "b"}), UnknownName);
    net.add_connection(ConnectionSpec{"ab", {"a"}, "b"});
    GateSpec g;
    g.name = "c"; g.kind = GateKind::Converge; g.connection = "ab";
    EXPECT_THROW(net.add_gate(g), ValueError);
    g.kind = GateKind::Activate; g.src_context = "sctx";
    EXPECT_THROW(net.add_gate(g), ValueError);
    g.src_context = "hctx";
    EXPECT_THROW(net.add_gate(g), ShapeError);
    ConnectionSpec bad{"aa", {"a"}, "b"};
    bad.kind = ConnKind::Auto;
    EXPECT_THROW(net.add_connection(bad), ValueError);
    try {
        net.region("missing");
        FAIL();
    } catch (const UnknownName& e) {
        EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos);
    }
}

// Issue 39: the network-wide representation switch. A connection left at Auto takes the
// network's representation on the same codes (low-rank falling back to dense where its
// sources are not discrete); one that names its own keeps it; and spectral and dense
// weights store and recall the same attractors on an orthogonal code.
TEST(Network, RepresentationSwitchChoosesTheWeightsOfAutoConnections) {
    auto make = [](Representation rep) {
        auto net = std::make_unique<Network>(5, false, rep);
        RegionSpec a{"a", 256};
        a.code = CodeKind::Orthogonal;
        a.blocks = 2;
        a.space = "A";
        net->add_region(a);
        net->add_region(RegionSpec{"t", 64, Activation::Tanh});
        auto add = [&](const std::string& name, const std::string& src, const std::string& tgt, ConnKind kind,
                       Representation own = Representation::Auto) {
            ConnectionSpec c;
            c.name = name;
            c.sources = {src};
            c.target = tgt;
            c.kind = kind;
            c.representation = own;
            net->add_connection(c);
        };
        add("auto", "a", "a", ConnKind::Auto);
        add("from_tanh", "t", "a", ConnKind::Hetero);
        add("own", "a", "a", ConnKind::Hetero, Representation::Spectral);
        return net;
    };
    auto kind = [](const Connection& c) {
        return c.spectral() ? std::string("spectral") : c.weights().is_dense() ? std::string("dense") : std::string("lowrank");
    };
    const auto spectral = make(Representation::Auto), low = make(Representation::LowRank),
               dense = make(Representation::Dense);
    EXPECT_EQ(kind(spectral->connection("auto")), "spectral");
    EXPECT_EQ(kind(low->connection("auto")), "lowrank");
    EXPECT_EQ(kind(low->connection("from_tanh")), "dense");  // tanh sources are not discrete
    EXPECT_EQ(kind(dense->connection("auto")), "dense");
    EXPECT_EQ(kind(dense->connection("from_tanh")), "dense");
    for (const auto* net : {&spectral, &low, &dense}) EXPECT_EQ(kind((*net)->connection("own")), "spectral");
    EXPECT_EQ(make(Representation::Spectral)->connection("auto").spectral(), true);
    // The same learning and recall on each: every state equal.
    Rng rng(1);
    std::vector<Vec> pats;
    for (int k = 0; k < 6; ++k) pats.push_back(spectral->region("a").codebook().pattern(
                                    spectral->region("a").codebook().add("p" + std::to_string(k), spectral->rng())));
    for (const auto* net : {&spectral, &low, &dense}) {
        for (const Vec& p : pats) {
            (*net)->region("a").set_output(p);
            (*net)->connection("auto").learn(nullptr, nullptr, false, false);
        }
    }
    for (int trial = 0; trial < 6; ++trial) {
        Vec cue = pats[trial];
        for (int i = 0; i < 20; ++i) cue[static_cast<int>(rng.next() % 256)] *= -1.0f;
        for (const auto* net : {&spectral, &low, &dense}) {
            (*net)->region("a").set_output(cue);
            (*net)->connection("auto").converge(20);
        }
        EXPECT_EQ(spectral->region("a").output(), pats[trial]);
        EXPECT_EQ(low->region("a").output(), pats[trial]);
        EXPECT_EQ(dense->region("a").output(), pats[trial]);
    }
}

// state_difference: 0 exactly for one description built twice and stepped alike, the
// largest unit difference once a region differs, and ShapeError for other regions.
TEST(Network, StateDifferenceIsZeroForEqualStatesAndTheLargestUnitGapElse) {
    auto make = [](Representation rep) {
        auto net = std::make_unique<Network>(2, false, rep);
        RegionSpec a{"a", 64};
        a.code = CodeKind::Orthogonal;
        a.blocks = 2;
        net->add_region(a);
        net->add_region(RegionSpec{"t", 8, Activation::Tanh});
        return net;
    };
    auto x = make(Representation::Auto), y = make(Representation::Dense);
    for (const auto& [name, d] : state_difference(*x, *y)) EXPECT_EQ(d, 0.0) << name;
    Vec v = x->region("t").output();
    v[3] += 0.25f;
    x->region("t").set_output(v);
    const auto diff = state_difference(*x, *y);
    ASSERT_EQ(diff.size(), 2u);
    EXPECT_EQ(diff[0].second, 0.0);
    EXPECT_FLOAT_EQ(static_cast<float>(diff[1].second), 0.25f);
    Network other(2);
    other.add_region(RegionSpec{"a", 64});
    other.add_region(RegionSpec{"u", 8});
    EXPECT_THROW(state_difference(*x, other), ShapeError);
}
