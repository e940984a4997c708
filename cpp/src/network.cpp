#include "neuroceril/network.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <unordered_set>

namespace nc {

namespace {

constexpr int kPhases = static_cast<int>(GateKind::Halt) + 1;

const char* kind_name(GateKind k) {
    static const std::array<const char*, kPhases> names = {
        "learn", "stash", "activate", "noise", "bias", "read", "converge", "print", "halt"};
    return names[static_cast<int>(k)];
}

}  // namespace

Network::Network(uint64_t seed, bool symbolic, Representation representation)
    : rng_(seed), symbolic_(symbolic), representation_(representation) {}

int Network::add_region(const RegionSpec& spec) {
    if (region_of_.count(spec.name)) throw ValueError("region '" + spec.name + "' already exists");
    const std::string where = "region '" + spec.name + "'";
    if (spec.size <= 0) throw ValueError(where + " must have at least one unit");
    const bool pow2 = (spec.size & (spec.size - 1)) == 0;
    if (spec.code == CodeKind::Hadamard && (spec.activation != Activation::Sign || !pow2))
        throw ValueError(where + ": a Hadamard code book needs a sign region whose size is a power of two");
    if (spec.code == CodeKind::Orthogonal) {
        const int blk = spec.blocks > 0 && spec.size % spec.blocks == 0 ? spec.size / spec.blocks : 0;
        if (blk == 0 || (blk & (blk - 1)) != 0)
            throw ValueError(where + ": an orthogonal code needs " + std::to_string(spec.size) + " units in " +
                             std::to_string(spec.blocks) + " blocks whose size is a power of two");
    }
    auto make = [&]() -> std::shared_ptr<Codebook> {
        const std::string space = spec.space.empty() ? spec.name : spec.space;
        if (symbolic_ || spec.code == CodeKind::Random) {
            auto cb = std::make_shared<Codebook>(spec.size, spec.activation, spec.code, spec.lambda, spec.pad);
            cb->set_names_only(symbolic_);
            return cb;
        }
        const int blocks = spec.code == CodeKind::Hadamard ? 1 : spec.blocks;
        const int block = spec.size / blocks;
        std::vector<uint64_t> signs;
        std::vector<int> order;
        if (spec.code == CodeKind::Orthogonal && spec.activation != Activation::Heaviside) {
            // The order in which rows are handed out is a seeded shuffle. Row 0 (all
            // ones) is kept out, as in the Hadamard code: without sign flips it is the
            // state of a region given no input (sign(0) = +1), which so stays one
            // coefficient per block. Flips make the rows look like random patterns, but
            // then that state has every coefficient.
            if (spec.flips) {
                signs.resize((static_cast<std::size_t>(spec.size) + 63) / 64);
                for (uint64_t& w : signs) w = rng_.next();
                if (spec.size % 64) signs.back() &= (1ULL << (spec.size % 64)) - 1;
            }
            for (int q = 1; q < block; ++q) order.push_back(q);
            for (std::size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng_.next() % i]);
        } else if (spec.code == CodeKind::Orthogonal) {
            for (int b = 0; b < blocks; ++b) order.push_back(b);  // block masks, one per symbol
        } else {
            for (int q = 1; q < block; ++q) order.push_back(q);
        }
        auto basis = signs.empty() ? std::make_shared<Basis>(spec.size, blocks, std::vector<float>{})
                                   : std::make_shared<Basis>(spec.size, blocks, std::move(signs));
        return std::make_shared<Codebook>(std::move(basis), spec.activation, spec.code, spec.pad, std::move(order),
                                          space);
    };
    std::shared_ptr<Codebook> cb;
    if (!spec.space.empty()) {
        auto it = spaces_.find(spec.space);
        if (it != spaces_.end()) {
            cb = it->second;
            const Region& first = *regions_[region_of_.at(first_of_space(spec.space))];
            if (first.size() != spec.size || first.spec().code != spec.code || first.spec().blocks != spec.blocks ||
                first.spec().flips != spec.flips)
                throw ValueError(where + " joins pattern space '" + spec.space + "' of region '" + first.name() +
                                 "' but differs from it in size, code, blocks or flips");
        } else {
            cb = make();
            spaces_.emplace(spec.space, cb);
        }
    } else {
        cb = make();
    }
    regions_.push_back(std::make_unique<Region>(spec, cb));
    const int i = static_cast<int>(regions_.size()) - 1;
    region_of_.emplace(spec.name, i);
    return i;
}

std::string Network::first_of_space(const std::string& space) const {
    for (const auto& r : regions_)
        if (r->spec().space == space) return r->name();
    throw UnknownName("no region in space '" + space + "'");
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
    ConnectionSpec s = spec;
    if (s.representation == Representation::Auto && !symbolic_) {
        // The network's default (see the constructor); Spectral is what Auto picks.
        if (representation_ == Representation::Dense) {
            s.representation = Representation::Dense;
        } else if (representation_ == Representation::LowRank) {
            bool discrete = true;
            for (const Region* r : sources) discrete = discrete && r->discrete();
            s.representation = discrete ? Representation::LowRank : Representation::Dense;
        }
    }
    connections_.push_back(std::make_unique<Connection>(s, std::move(sources), &region(spec.target)));
    connections_.back()->set_symbolic(symbolic_);
    const int i = static_cast<int>(connections_.size()) - 1;
    conn_of_.emplace(spec.name, i);
    tracked_.push_back(0);
    cleared_.add_connection();
    marked_.add_connection();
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
    open_known_.clear();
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
    controller_regions_.clear();
    for (int c : conns)
        for (const Region* r : connections_[c]->sources())
            controller_regions_.push_back(region_index(r->name()));
    readout_ = std::move(conns);
}

const std::vector<int>& Network::gates_of_state(int id) {
    if (id >= 0 && static_cast<std::size_t>(id) < open_known_.size() && open_known_[id]) return open_of_state_[id];
    const Region& g = *regions_[gate_region_];
    if (id < 0 || id >= g.codebook().size())
        throw Error("the controller reached a state with no learned gate pattern (" + g.id_name(id) +
                    ") at timestep " + std::to_string(t_));
    std::vector<int> open;
    const auto p = g.codebook().pattern(id);
    for (int i = 0; i < num_gates(); ++i)
        if (p[i] > 0.0f || gates_[i].spec.always_open) open.push_back(i);
    if (static_cast<std::size_t>(id) >= open_known_.size()) {
        open_known_.resize(g.codebook().size(), 0);
        open_of_state_.resize(g.codebook().size());
    }
    open_known_[id] = 1;
    return open_of_state_[id] = std::move(open);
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
        if (self_check)
            for (int r : controller_regions_) check_symbol(*regions_[r], "the controller state", false);
        Region& g = *regions_[gate_region_];
        if (g.size() < num_gates())
            throw ShapeError("gate region '" + g.name() + "' has " + std::to_string(g.size()) +
                             " units for " + std::to_string(num_gates()) + " gates");
        for (int c : readout_) connections_[c]->activate(nullptr, nullptr);
        g.cycle();
        const Vec& out = g.output();
        for (int i = 0; i < num_gates(); ++i)
            if (out[i] > 0.0f || gates_[i].spec.always_open) open.push_back(i);
    } else {
        for (int i = 0; i < num_gates(); ++i)
            if (gates_[i].spec.always_open) open.push_back(i);
    }
    return open;
}

Mask Network::mask_of(int region) const {
    const Region& r = *regions_.at(region);
    // Whole blocks (each block's only coefficient its DC term, B) are a block mask.
    if (r.spectral()) return mask_of_spec(r, r.output_spec());
    return Mask::from_state(r.output());
}

Mask* Network::context(int region, Mask& storage) {
    if (region < 0) return nullptr;
    storage = mask_of(region);
    return &storage;
}

void Network::fail(const std::string& what, const Region* r) const {
    const std::string name = r ? r->name() : "";
    throw SelfCheckError("self-check failed at timestep " + std::to_string(t_) + (r ? ", region '" + name + "'" : "") +
                             ": " + what,
                         t_, name);
}

void Network::check_symbol(const Region& r, const char* what, bool junk_ok) const {
    const Codebook& cb = r.codebook();
    const auto [i, sim] = r.spectral() ? cb.decode(r.output_spec()) : cb.decode(r.output());
    if (sim >= check_high || (junk_ok && sim <= check_low)) return;
    const std::string best = i >= 0 ? "'" + cb.symbol(i) + "'" : "no symbol";
    fail(std::string(what) + " is no symbol of its code book (nearest " + best + ", similarity " +
             std::to_string(sim) + ", needed " + std::to_string(check_high) + ")",
         &r);
}

void Network::guard(const std::string& region, const std::string& message) {
    const int i = region_index(region);
    if (message.empty()) throw ValueError("the guard of region '" + region + "' needs a message");
    if (guard_of_.size() <= static_cast<std::size_t>(i)) guard_of_.resize(i + 1);
    guard_of_[i] = message;
}

void Network::check_guard(const Region& r, const std::string& message) const {
    float sim = 1.0f;
    if (r.codebook().names_only()) {
        if (r.state_id() != kJunk) return;
        sim = 0.0f;
    } else {
        sim = (r.spectral() ? r.codebook().decode(r.output_spec()) : r.codebook().decode(r.output())).second;
        if (sim >= guard_threshold) return;
    }
    char similarity[32];
    std::snprintf(similarity, sizeof similarity, "%.2f", sim);
    throw CapacityError("at timestep " + std::to_string(t_) + ", region '" + r.name() +
                            "' holds no symbol of its code book (similarity " + similarity + "): " + message,
                        t_, r.name());
}

void Network::reset_counts() {
    std::fill(gate_counts_.begin(), gate_counts_.end(), 0);
    t_ = 0;
    clear_events();
}

void Network::clear_events() {
    events_.clear();
    cleared_.restart(t_);
    marked_on_ = false;
    step_events_.clear();
    log_complete_ = true;
}

void Network::track_lifespans(const std::string& connection) {
    const int i = connection_index(connection);
    tracked_[i] = 1;
    cleared_.track(i);
    marked_.track(i);
}

void Network::record(const Event& e) {
    step_events_.push_back(e);
    cleared_.add(e);
    if (marked_on_) marked_.add(e);
    if (record_events) events_.push_back(e);
    else log_complete_ = false;
}

namespace {

// The first event at or after timestep `since` (events are appended in time order).
std::vector<Event>::const_iterator window_start(const std::vector<Event>& ev, long long since) {
    return std::lower_bound(ev.begin(), ev.end(), since, [](const Event& e, long long t) { return e.t < t; });
}

}  // namespace

const EventSummary* Network::summary_for(long long since) const {
    if (since <= cleared_.since()) return &cleared_;
    if (marked_on_ && since == marked_.since()) return &marked_;
    return nullptr;
}

std::vector<EventCounts> Network::event_counts(long long since) const {
    if (const EventSummary* s = summary_for(since)) return s->counts();
    if (!log_complete_)
        throw ValueError("no event summary starts at timestep " + std::to_string(since) +
                                    " and the network kept no event log (record_events)");
    EventSummary fold(since, std::vector<char>(connections_.size(), 0));
    for (auto it = window_start(events_, since); it != events_.end(); ++it) fold.add(*it);
    return fold.counts();
}

std::vector<Lifespan> Network::lifespans(int connection, long long since) const {
    if (connection < 0 || connection >= num_connections())
        throw UnknownName("no connection with index " + std::to_string(connection));
    const EventSummary* s = summary_for(since);
    if (s && s->tracks(connection)) return s->lifespans(connection);
    if (!log_complete_)
        throw ValueError("the lifespans of '" + connections_[connection]->name() + "' from timestep " +
                                    std::to_string(since) +
                                    " are not tracked and the network kept no event log (record_events)");
    std::vector<char> only(connections_.size(), 0);
    only[connection] = 1;
    EventSummary fold(since, only);
    for (auto it = window_start(events_, since); it != events_.end(); ++it)
        if (it->connection == connection) fold.add(*it);
    return fold.lifespans(connection);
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
    step_events_.clear();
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
        if (c.spec().record) record({t_, EventKind::Learn, g.connection, id, fresh ? 1 : 0});
    });
    run_phase(GateKind::Stash, [&](const Gate& g) {
        if (sym) regions_[g.region]->stash_state_id();
        else regions_[g.region]->stash_output();
    });
    run_phase(GateKind::Activate, [&](const Gate& g) {
        Connection& c = *connections_[g.connection];
        if (sym) {
            c.sym_activate(ctx_id(g.src_ctx));
            return;
        }
        if (self_check && c.spec().decision)
            for (const Region* r : c.sources()) check_symbol(*r, "a source of a decision", true);
        c.activate(context(g.src_ctx, ms), context(g.tgt_ctx, mt));
        if (self_check && c.kind() == ConnKind::Compare) {
            // A match is a decision too: a similarity far from both 1 and 0 is crosstalk.
            const float sim = c.last_similarity();
            if (sim > compare_low && sim < compare_high)
                fail("compare '" + c.name() + "' found similarity " + std::to_string(sim) +
                         ", neither a match nor a mismatch",
                     &c.target());
        }
    });
    run_phase(GateKind::Noise, [&](const Gate& g) {
        Region& r = *regions_[g.region];
        if (sym) {
            r.drive_id(r.fresh_id());
            return;
        }
        if (r.spectral()) {
            try {
                r.clamp_spec(r.target_preactivation(r.codebook().fresh_spec()));
            } catch (const CapacityError& e) {
                throw CapacityError("self-check failed at timestep " + std::to_string(t_) + ", region '" + r.name() +
                                        "': a new memory is needed but " + e.what(),
                                    t_, r.name());
            }
            return;
        }
        const RegionSpec& s = r.spec();
        r.clamp(r.target_preactivation(rng_.pattern(r.size(), s.activation, s.lambda, s.pad)));
    });
    run_phase(GateKind::Bias, [&](const Gate& g) {
        Region& r = *regions_[g.region];
        if (sym) r.drive_id(g.symbol);
        else if (r.spectral()) r.drive_spec(r.target_preactivation(r.codebook().spec(g.symbol)));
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
        const int id = r.codebook().index(sym_name);
        if (sym) r.drive_id(id);
        else if (r.spectral()) r.clamp_spec(r.target_preactivation(r.codebook().spec(id)));
        else r.clamp(r.target_preactivation(r.codebook().pattern(id)));
    });
    for (std::size_t i = 0; i < regions_.size(); ++i) {
        if (static_cast<int>(i) == gate_region_) continue;
        Region& r = *regions_[i];
        const bool changed = sym ? r.cycle_id() : r.cycle();
        // Only a change can leave the code book: an unchanged state was checked before.
        if (changed && i < guard_of_.size() && !guard_of_[i].empty()) check_guard(r, guard_of_[i]);
    }
    if (!sym && noise_rate_ > 0.0) flip_units();
    run_phase(GateKind::Converge, [&](const Gate& g) {
        Connection& c = *connections_[g.connection];
        // A converge from a stored pattern must stay there: its attractor is lost
        // otherwise. One from junk (a lookup that found nothing, a mixture) may wander:
        // the machine retrieves speculatively, next to the check that decides.
        Spec start;
        const bool watch = !sym && self_check && c.target().spectral();
        if (watch) start = c.target().output_spec();
        const int iters = sym ? c.sym_converge() : c.converge(converge_iters);
        if (watch && !c.converged() &&
            start.nnz() <= 4 * static_cast<std::size_t>(c.target().basis()->blocks())) {
            const auto [k, sim] = c.target().codebook().decode(start);
            if (sim >= check_high)
                fail("converge through '" + c.name() + "' from '" + c.target().codebook().symbol(k) +
                         "' reached no fixed point in " + std::to_string(iters) + " iterations",
                     &c.target());
        }
        if (c.spec().record) {
            // The retrieved pattern's id costs a lookup: only lifespans and the log need it.
            const bool need_id = record_events || tracked_[g.connection];
            const int pid = !need_id ? -1 : sym ? c.sym_pattern_id(c.target().state_id()) : c.target_pattern_id();
            record({t_, EventKind::Retrieve, g.connection, pid, iters});
        }
    });
    run_phase(GateKind::Print, [&](const Gate& g) {
        const Region& r = *regions_[g.region];
        auto* out = outputs_ ? outputs_ : &printed_;
        if (sym) {
            out->push_back({t_, r.id_name(r.state_id()), r.state_id() == kJunk ? 0.0f : 1.0f, g.region});
        } else {
            auto [i, sim] = r.spectral() ? r.codebook().decode(r.output_spec()) : r.codebook().decode(r.output());
            if (self_check && sim < check_high)
                fail("the printed state is no symbol of its code book (nearest " +
                         (i >= 0 ? "'" + r.codebook().symbol(i) + "'" : std::string("none")) + ", similarity " +
                         std::to_string(sim) + ")",
                     &r);
            out->push_back({t_, i >= 0 ? r.codebook().symbol(i) : std::string(), sim, g.region});
        }
        if (!window_marker_.empty() && out->back().symbol == window_marker_) {
            // The marked window starts again with this step: its events so far count.
            marked_.restart(t_);
            marked_on_ = true;
            for (const Event& e : step_events_) marked_.add(e);
        }
    });
    bool halted = false;
    run_phase(GateKind::Halt, [&](const Gate&) { halted = true; });
    ++t_;
    return halted;
}

void Network::freeze_long_term() {
    for (auto& c : connections_) c->freeze_long_term();
    std::unordered_set<Codebook*> books;
    for (auto& r : regions_) books.insert(&r->codebook());
    for (Codebook* b : books) b->mark_long_term();
    separated_ = true;
}

void Network::clear_short_term() {
    if (!separated_) throw Error("the network has one memory (unified layout): there is no short-term memory to clear");
    for (auto& c : connections_) c->clear_short_term();
    std::unordered_set<Codebook*> books;
    for (auto& r : regions_) books.insert(&r->codebook());
    for (Codebook* b : books) b->forget_short_term();
}

void Network::set_unit_noise(const std::vector<std::string>& regions, double rate, uint64_t seed) {
    if (!(rate >= 0.0 && rate <= 1.0)) throw ValueError("unit noise: the flip probability must be in [0, 1]");
    std::vector<int> ids;
    for (const auto& name : regions) {
        const int i = region_index(name);
        if (regions_[i]->activation() != Activation::Sign)
            throw ValueError("unit noise flips bipolar units: region '" + name + "' is not a sign region");
        ids.push_back(i);
    }
    noise_regions_ = std::move(ids);
    noise_rate_ = rate;
    noise_rng_ = Rng(seed);
}

void Network::flip_units() {
    // Geometric gaps between flipped units: the cost is the flips, not the units.
    const double log_keep = noise_rate_ < 1.0 ? std::log1p(-noise_rate_) : 0.0;
    auto gap = [&]() -> long long {
        if (noise_rate_ >= 1.0) return 0;
        const double u = 1.0 - noise_rng_.uniform();  // in (0, 1]
        return static_cast<long long>(std::floor(std::log(u) / log_keep));
    };
    for (int i : noise_regions_) {
        Region& r = *regions_[i];
        const long long n = r.size();
        long long pos = gap();
        if (pos >= n) continue;
        Vec x = r.output();
        while (pos < n) {
            x[pos] = -x[pos];
            ++noise_flips_;
            pos += 1 + gap();
        }
        r.assign_output(x);
    }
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
