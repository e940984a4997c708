#include "neuroceril/network.hpp"

#include <algorithm>
#include <array>

namespace nc {

namespace {

constexpr int kPhases = static_cast<int>(GateKind::Halt) + 1;

const char* kind_name(GateKind k) {
    static const std::array<const char*, kPhases> names = {
        "learn", "stash", "activate", "noise", "bias", "read", "converge", "print", "halt"};
    return names[static_cast<int>(k)];
}

}  // namespace

Network::Network(uint64_t seed, bool symbolic) : rng_(seed), symbolic_(symbolic) {}

int Network::add_region(const RegionSpec& spec) {
    if (region_of_.count(spec.name)) throw ValueError("region '" + spec.name + "' already exists");
    regions_.push_back(std::make_unique<Region>(spec));
    if (symbolic_) regions_.back()->codebook().set_names_only(true);
    const int i = static_cast<int>(regions_.size()) - 1;
    region_of_.emplace(spec.name, i);
    return i;
}

int Network::region_index(const std::string& name) const {
    auto it = region_of_.find(name);
    if (it == region_of_.end()) throw UnknownName("unknown region '" + name + "'");
    return it->second;
}

int Network::connection_index(const std::string& name) const {
    auto it = conn_of_.find(name);
    if (it == conn_of_.end()) throw UnknownName("unknown connection '" + name + "'");
    return it->second;
}

int Network::gate_index(const std::string& name) const {
    auto it = gate_of_.find(name);
    if (it == gate_of_.end()) throw UnknownName("unknown gate '" + name + "'");
    return it->second;
}

Region& Network::region(const std::string& name) { return *regions_[region_index(name)]; }
Connection& Network::connection(const std::string& name) { return *connections_[connection_index(name)]; }

int Network::add_connection(const ConnectionSpec& spec) {
    if (spec.name.empty()) throw ValueError("a connection needs a name");
    if (conn_of_.count(spec.name)) throw ValueError("connection '" + spec.name + "' already exists");
    std::vector<Region*> sources;
    for (const auto& s : spec.sources) sources.push_back(&region(s));
    if (symbolic_ && spec.rule == Rule::Hebbian)
        throw ValueError("connection '" + spec.name + "': symbolic mode models store-erase learning only");
    connections_.push_back(std::make_unique<Connection>(spec, std::move(sources), &region(spec.target)));
    connections_.back()->set_symbolic(symbolic_);
    const int i = static_cast<int>(connections_.size()) - 1;
    conn_of_.emplace(spec.name, i);
    return i;
}

int Network::add_gate(const GateSpec& spec) {
    const std::string where = "gate '" + spec.name + "' (" + kind_name(spec.kind) + ")";
    if (spec.name.empty()) throw ValueError("a gate needs a name");
    if (gate_of_.count(spec.name)) throw ValueError(where + " already exists");
    Gate g{spec, spec.kind};
    switch (spec.kind) {
        case GateKind::Learn:
        case GateKind::Activate:
        case GateKind::Converge: {
            if (spec.connection.empty()) throw ValueError(where + " needs a connection");
            g.connection = connection_index(spec.connection);
            const Connection& c = *connections_[g.connection];
            if (spec.kind == GateKind::Converge && c.kind() != ConnKind::Auto)
                throw ValueError(where + ": '" + spec.connection + "' is not auto-associative");
            if (!spec.src_context.empty()) {
                g.src_ctx = region_index(spec.src_context);
                const bool paired = c.kind() == ConnKind::Compare && c.sources().size() == 2 &&
                                    regions_[g.src_ctx]->size() == c.sources()[0]->size();
                if (!paired && regions_[g.src_ctx]->size() != c.source_size())
                    throw ShapeError(where + ": source context '" + spec.src_context + "' has " +
                                     std::to_string(regions_[g.src_ctx]->size()) + " units, the source has " +
                                     std::to_string(c.source_size()));
            }
            if (!spec.tgt_context.empty()) {
                g.tgt_ctx = region_index(spec.tgt_context);
                if (regions_[g.tgt_ctx]->size() != c.target().size())
                    throw ShapeError(where + ": target context '" + spec.tgt_context + "' has " +
                                     std::to_string(regions_[g.tgt_ctx]->size()) + " units, the target has " +
                                     std::to_string(c.target().size()));
            }
            if (symbolic_ && g.tgt_ctx >= 0)
                throw ValueError(where + ": symbolic mode cannot emulate a target context (a partial overwrite)");
            for (int ctx : {g.src_ctx, g.tgt_ctx})
                if (ctx >= 0 && regions_[ctx]->activation() != Activation::Heaviside)
                    throw ValueError(where + ": context region '" + regions_[ctx]->name() +
                                     "' must have heaviside activation");
            break;
        }
        case GateKind::Stash:
        case GateKind::Noise:
        case GateKind::Bias:
        case GateKind::Read:
        case GateKind::Print:
            if (spec.region.empty()) throw ValueError(where + " needs a region");
            g.region = region_index(spec.region);
            if (spec.kind == GateKind::Bias) g.symbol = regions_[g.region]->codebook().index(spec.symbol);
            break;
        case GateKind::Halt:
            break;
    }
    gates_.push_back(g);
    gate_counts_.push_back(0);
    open_of_state_.clear();
    const int i = static_cast<int>(gates_.size()) - 1;
    gate_of_.emplace(spec.name, i);
    return i;
}

void Network::set_controller(const std::string& gate_region, const std::vector<std::string>& readout) {
    const int gr = region_index(gate_region);
    std::vector<int> conns;
    for (const auto& name : readout) {
        const int c = connection_index(name);
        if (&connections_[c]->target() != regions_[gr].get())
            throw ValueError("readout connection '" + name + "' does not target '" + gate_region + "'");
        conns.push_back(c);
    }
    gate_region_ = gr;
    readout_ = std::move(conns);
}

const std::vector<int>& Network::gates_of_state(int id) {
    auto it = open_of_state_.find(id);
    if (it != open_of_state_.end()) return it->second;
    const Region& g = *regions_[gate_region_];
    if (id < 0 || id >= g.codebook().size())
        throw Error("the controller reached a state with no learned gate pattern (" + g.id_name(id) +
                    ") at timestep " + std::to_string(t_));
    std::vector<int> open;
    const auto p = g.codebook().pattern(id);
    for (int i = 0; i < num_gates(); ++i)
        if (p[i] > 0.0f || gates_[i].spec.always_open) open.push_back(i);
    return open_of_state_.emplace(id, std::move(open)).first->second;
}

const std::vector<int>& Network::controller_gates() {
    std::vector<int>& open = open_;
    open.clear();
    if (gate_region_ >= 0 && symbolic_) {
        Region& g = *regions_[gate_region_];
        for (int c : readout_) connections_[c]->sym_activate(-1);
        g.cycle_id();
        open = gates_of_state(g.state_id());
    } else if (gate_region_ >= 0) {
        Region& g = *regions_[gate_region_];
        if (g.size() < num_gates())
            throw ShapeError("gate region '" + g.name() + "' has " + std::to_string(g.size()) +
                             " units for " + std::to_string(num_gates()) + " gates");
        for (int c : readout_) connections_[c]->activate(nullptr, nullptr);
        g.cycle();
        for (int i = 0; i < num_gates(); ++i)
            if (g.output()[i] > 0.0f || gates_[i].spec.always_open) open.push_back(i);
    } else {
        for (int i = 0; i < num_gates(); ++i)
            if (gates_[i].spec.always_open) open.push_back(i);
    }
    return open;
}

Mask* Network::context(int region, Mask& storage) {
    if (region < 0) return nullptr;
    storage = Mask::from_state(regions_[region]->output());
    return &storage;
}

void Network::reset_counts() {
    std::fill(gate_counts_.begin(), gate_counts_.end(), 0);
    events_.clear();
    t_ = 0;
}

bool Network::step(const std::vector<int>* open_in) {
    if (!open_in) return run_step(controller_gates());
    std::vector<int> open = *open_in;
    for (int i : open)
        if (i < 0 || i >= num_gates()) throw UnknownName("no gate with index " + std::to_string(i));
    for (int i = 0; i < num_gates(); ++i)
        if (gates_[i].spec.always_open && std::find(open.begin(), open.end(), i) == open.end())
            open.push_back(i);
    return run_step(open);
}

bool Network::run_step(const std::vector<int>& open_gates) {
    // Canonical order: by kind, then by gate index. A reused buffer keeps the hot loop
    // free of allocations.
    std::vector<int>& open = order_;
    open.assign(open_gates.begin(), open_gates.end());
    std::sort(open.begin(), open.end(), [this](int a, int b) {
        const int ka = static_cast<int>(gates_[a].kind), kb = static_cast<int>(gates_[b].kind);
        return ka != kb ? ka < kb : a < b;
    });
    std::size_t pos = 0;
    auto run_phase = [&](GateKind k, auto&& fn) {
        while (pos < open.size() && gates_[open[pos]].kind == k) {
            fn(gates_[open[pos]]);
            ++gate_counts_[open[pos]];
            ++pos;
        }
    };
    Mask ms, mt;
    const bool sym = symbolic_;
    // Symbolic contexts are the context region's state id; -1 means "no context".
    auto ctx_id = [&](int region) { return region < 0 ? -1 : regions_[region]->state_id(); };
    run_phase(GateKind::Learn, [&](const Gate& g) {
        Connection& c = *connections_[g.connection];
        auto [id, fresh] = sym ? c.sym_learn(ctx_id(g.src_ctx), g.spec.src_stash, g.spec.tgt_stash)
                               : c.learn(context(g.src_ctx, ms), context(g.tgt_ctx, mt), g.spec.src_stash,
                                         g.spec.tgt_stash);
        if (record_events && c.spec().record) events_.push_back({t_, EventKind::Learn, g.connection, id, fresh ? 1 : 0});
    });
    run_phase(GateKind::Stash, [&](const Gate& g) {
        if (sym) regions_[g.region]->stash_state_id();
        else regions_[g.region]->stash_output();
    });
    run_phase(GateKind::Activate, [&](const Gate& g) {
        Connection& c = *connections_[g.connection];
        if (sym) c.sym_activate(ctx_id(g.src_ctx));
        else c.activate(context(g.src_ctx, ms), context(g.tgt_ctx, mt));
    });
    run_phase(GateKind::Noise, [&](const Gate& g) {
        Region& r = *regions_[g.region];
        if (sym) {
            r.drive_id(r.fresh_id());
            return;
        }
        const RegionSpec& s = r.spec();
        r.clamp(r.target_preactivation(rng_.pattern(r.size(), s.activation, s.lambda, s.pad)));
    });
    run_phase(GateKind::Bias, [&](const Gate& g) {
        Region& r = *regions_[g.region];
        if (sym) r.drive_id(g.symbol);
        else r.drive(r.target_preactivation(r.codebook().pattern(g.symbol)));
    });
    run_phase(GateKind::Read, [&](const Gate& g) {
        Region& r = *regions_[g.region];
        if (pending_inputs() == 0) {
            input_exhausted_ = true;
            return;
        }
        const std::string& sym_name = input_queue_[input_pos_];
        if (!r.codebook().contains(sym_name))
            throw UnknownName("input #" + std::to_string(input_pos_) + " '" + sym_name +
                              "' is not in the code book of region '" + r.name() + "'");
        ++input_pos_;
        if (sym) r.drive_id(r.codebook().index(sym_name));
        else r.clamp(r.target_preactivation(r.codebook().pattern(sym_name)));
    });
    for (auto& r : regions_) {
        if (gate_region_ >= 0 && r.get() == regions_[gate_region_].get()) continue;
        if (sym) r->cycle_id();
        else r->cycle();
    }
    run_phase(GateKind::Converge, [&](const Gate& g) {
        Connection& c = *connections_[g.connection];
        const int iters = sym ? c.sym_converge() : c.converge(converge_iters);
        if (record_events && c.spec().record) {
            const int pid = sym ? c.sym_pattern_id(c.target().state_id()) : c.pattern_id(c.target().output());
            events_.push_back({t_, EventKind::Retrieve, g.connection, pid, iters});
        }
    });
    run_phase(GateKind::Print, [&](const Gate& g) {
        const Region& r = *regions_[g.region];
        auto* out = outputs_ ? outputs_ : &printed_;
        if (sym) {
            out->push_back({t_, r.id_name(r.state_id()), r.state_id() == kJunk ? 0.0f : 1.0f, g.region});
            return;
        }
        auto [i, sim] = r.codebook().decode(r.output());
        out->push_back({t_, i >= 0 ? r.codebook().symbol(i) : std::string(), sim, g.region});
    });
    bool halted = false;
    run_phase(GateKind::Halt, [&](const Gate&) { halted = true; });
    ++t_;
    return halted;
}

void Network::feed(const std::vector<std::string>& inputs) {
    if (input_pos_ == input_queue_.size()) {
        input_queue_.clear();
        input_pos_ = 0;
    }
    input_queue_.insert(input_queue_.end(), inputs.begin(), inputs.end());
}

RunResult Network::run(long long max_steps, const std::vector<std::string>& inputs) {
    feed(inputs);
    RunResult res;
    outputs_ = &res.outputs;
    input_exhausted_ = false;
    struct Reset {
        Network* n;
        ~Reset() { n->outputs_ = nullptr; }
    } reset{this};
    res.reason = StopReason::MaxSteps;
    while (res.steps < max_steps) {
        const std::vector<int>& open = controller_gates();
        bool reads = false;
        for (int i : open) reads = reads || gates_[i].kind == GateKind::Read;
        if (reads && pending_inputs() == 0) {
            // Stop before the step so that a caller can supply input and resume here.
            res.reason = StopReason::InputExhausted;
            break;
        }
        const bool halted = run_step(open);
        ++res.steps;
        if (halted) {
            res.reason = StopReason::Halted;
            break;
        }
    }
    return res;
}

}  // namespace nc
