#include "reference/io/pickle_reader.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <unordered_map>

#include "offnet/error.hpp"

namespace offnet::pickle {

const char* kind_name(Kind k) {
    switch (k) {
        case Kind::None: return "None";
        case Kind::Bool: return "bool";
        case Kind::Int: return "int";
        case Kind::Float: return "float";
        case Kind::String: return "str";
        case Kind::Bytes: return "bytes";
        case Kind::Tuple: return "tuple";
        case Kind::List: return "list";
        case Kind::Dict: return "dict";
        case Kind::Global: return "global";
        case Kind::Object: return "object";
    }
    return "?";
}

Value* Value::find(const std::string& key) const {
    if (kind != Kind::Dict) return nullptr;
    for (const auto& [k, v] : entries)
        if (k->kind == Kind::String && k->text == key) return v;
    return nullptr;
}

Value* Arena::make(Kind kind) {
    values_.emplace_back();
    values_.back().kind = kind;
    return &values_.back();
}

Value* Arena::make_int(int64_t v) {
    Value* x = make(Kind::Int);
    x->integer = v;
    return x;
}

Value* Arena::make_string(std::string s) {
    Value* x = make(Kind::String);
    x->text = std::move(s);
    return x;
}

namespace {

// Interprets one pickle program. Every read is bounds-checked against the input.
class Machine {
public:
    Machine(const std::string& bytes, size_t start, PickleHooks& hooks, Arena& arena, const std::string& where)
        : in_(bytes), hooks_(hooks), arena_(arena), where_(where), pos_(start),
          value_limit_(arena.size() +
                       std::max(kBaseValues, (bytes.size() - std::min(start, bytes.size())) / kBytesPerValue)) {}

    size_t pos() const { return pos_; }

    Value* run() {
        while (true) {
            require(pos_ < in_.size(), where_ + ": pickle ends without STOP (truncated?)");
            op_pos_ = pos_;
            op_ = static_cast<unsigned char>(in_[pos_++]);
            if (op_ == '.') break;
            step();
            if (arena_.size() > value_limit_)
                fail("the pickle makes more than " + std::to_string(value_limit_) + " values (2^21, or one per " +
                     std::to_string(kBytesPerValue) + " bytes): a value flood, not a checkpoint");
        }
        require(!stack_.empty(), where_ + ": malformed pickle: STOP with an empty stack");
        return stack_.back();
    }

private:
    [[noreturn]] void fail(const std::string& what) const {
        char op[8];
        std::snprintf(op, sizeof op, "0x%02x", op_);
        throw Error(where_ + ": malformed pickle at offset " + std::to_string(op_pos_) + " (opcode " + op +
                    "): " + what);
    }

    const char* take(uint64_t n) {
        if (n > in_.size() - pos_)
            fail("needs " + std::to_string(n) + " more bytes, file has " + std::to_string(in_.size() - pos_) +
                 " (truncated?)");
        const char* p = in_.data() + pos_;
        pos_ += static_cast<size_t>(n);
        return p;
    }
    uint64_t take_le(int n) {
        const unsigned char* p = reinterpret_cast<const unsigned char*>(take(static_cast<uint64_t>(n)));
        uint64_t v = 0;
        for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
        return v;
    }
    std::string take_line() {
        size_t end = in_.find('\n', pos_);
        if (end == std::string::npos) fail("unterminated text argument (truncated?)");
        std::string s = in_.substr(pos_, end - pos_);
        pos_ = end + 1;
        return s;
    }

    void push(Value* v) { stack_.push_back(v); }
    Value* pop() {
        size_t floor = marks_.empty() ? 0 : marks_.back();
        if (stack_.size() <= floor) fail("stack underflow");
        Value* v = stack_.back();
        stack_.pop_back();
        return v;
    }
    Value* top() {
        size_t floor = marks_.empty() ? 0 : marks_.back();
        if (stack_.size() <= floor) fail("stack underflow");
        return stack_.back();
    }
    // Pops everything above the newest MARK, and the mark itself.
    std::vector<Value*> pop_to_mark() {
        if (marks_.empty()) fail("no MARK on the stack");
        size_t m = marks_.back();
        marks_.pop_back();
        std::vector<Value*> items(stack_.begin() + static_cast<std::ptrdiff_t>(m), stack_.end());
        stack_.resize(m);
        return items;
    }
    Value* container(Kind k) {
        Value* v = top();
        if (!v->is(k)) fail(std::string("expected a ") + kind_name(k) + ", found a " + kind_name(v->kind));
        return v;
    }

    void memo_put(uint64_t index) { memo_[index] = top(); }
    void memo_get(uint64_t index) {
        auto it = memo_.find(index);
        if (it == memo_.end()) fail("memo index " + std::to_string(index) + " was never stored");
        push(it->second);
    }

    Value* tuple_of(std::vector<Value*> items) {
        Value* t = arena_.make(Kind::Tuple);
        t->items = std::move(items);
        return t;
    }
    void push_string(Kind kind, uint64_t len) {
        Value* s = arena_.make(kind);
        const char* p = take(len);
        s->text.assign(p, static_cast<size_t>(len));
        push(s);
    }
    void set_items(Value* dict, const std::vector<Value*>& kv) {
        if (kv.size() % 2) fail("SETITEMS with an odd number of values");
        for (size_t i = 0; i < kv.size(); i += 2) dict->entries.emplace_back(kv[i], kv[i + 1]);
    }
    void push_global(const std::string& module, const std::string& name) { push(hooks_.global(arena_, module, name)); }

    void step() {
        switch (op_) {
            case 0x80: take(1); break;  // PROTO
            case 0x95: take(8); break;  // FRAME: framing is only a buffering hint
            case '(': marks_.push_back(stack_.size()); break;
            case '0': pop(); break;          // POP
            case '1': pop_to_mark(); break;  // POP_MARK
            case '2': push(top()); break;    // DUP
            case 'N': push(arena_.make(Kind::None)); break;
            case 0x88:
            case 0x89: {
                Value* b = arena_.make(Kind::Bool);
                b->boolean = op_ == 0x88;
                push(b);
                break;
            }
            case 'J': push(arena_.make_int(static_cast<int32_t>(take_le(4)))); break;  // BININT
            case 'K': push(arena_.make_int(static_cast<int64_t>(take_le(1)))); break;  // BININT1
            case 'M': push(arena_.make_int(static_cast<int64_t>(take_le(2)))); break;  // BININT2
            case 0x8a:                                                                 // LONG1
            case 0x8b: {                                                               // LONG4
                uint64_t n = take_le(op_ == 0x8a ? 1 : 4);
                if (n > 8) fail("integer of " + std::to_string(n) + " bytes does not fit in int64");
                uint64_t v = n ? take_le(static_cast<int>(n)) : 0;
                if (n && n < 8 && (v >> (8 * n - 1)) & 1) v |= ~uint64_t(0) << (8 * n);  // sign-extend
                push(arena_.make_int(static_cast<int64_t>(v)));
                break;
            }
            case 'G': {  // BINFLOAT: big-endian IEEE double
                const unsigned char* p = reinterpret_cast<const unsigned char*>(take(8));
                uint64_t bits = 0;
                for (int i = 0; i < 8; ++i) bits = (bits << 8) | p[i];
                Value* f = arena_.make(Kind::Float);
                std::memcpy(&f->real, &bits, 8);
                push(f);
                break;
            }
            case 'X': push_string(Kind::String, take_le(4)); break;   // BINUNICODE
            case 0x8c: push_string(Kind::String, take_le(1)); break;  // SHORT_BINUNICODE
            case 0x8d: push_string(Kind::String, take_le(8)); break;  // BINUNICODE8
            case 'T': push_string(Kind::String, take_le(4)); break;   // BINSTRING
            case 'U': push_string(Kind::String, take_le(1)); break;   // SHORT_BINSTRING
            case 'B': push_string(Kind::Bytes, take_le(4)); break;    // BINBYTES
            case 'C': push_string(Kind::Bytes, take_le(1)); break;    // SHORT_BINBYTES
            case 0x8e: push_string(Kind::Bytes, take_le(8)); break;   // BINBYTES8
            case '}': push(arena_.make(Kind::Dict)); break;
            case ']': push(arena_.make(Kind::List)); break;
            case ')': push(tuple_of({})); break;
            case 'd': {  // DICT
                std::vector<Value*> kv = pop_to_mark();
                Value* d = arena_.make(Kind::Dict);
                set_items(d, kv);
                push(d);
                break;
            }
            case 'l': {  // LIST
                Value* l = arena_.make(Kind::List);
                l->items = pop_to_mark();
                push(l);
                break;
            }
            case 't': push(tuple_of(pop_to_mark())); break;
            case 0x85: {
                Value* a = pop();
                push(tuple_of({a}));
                break;
            }
            case 0x86: {
                Value* b = pop();
                Value* a = pop();
                push(tuple_of({a, b}));
                break;
            }
            case 0x87: {
                Value* c = pop();
                Value* b = pop();
                Value* a = pop();
                push(tuple_of({a, b, c}));
                break;
            }
            case 'a': {  // APPEND
                Value* v = pop();
                container(Kind::List)->items.push_back(v);
                break;
            }
            case 'e': {  // APPENDS
                std::vector<Value*> vs = pop_to_mark();
                Value* l = container(Kind::List);
                l->items.insert(l->items.end(), vs.begin(), vs.end());
                break;
            }
            case 's': {  // SETITEM
                Value* v = pop();
                Value* k = pop();
                container(Kind::Dict)->entries.emplace_back(k, v);
                break;
            }
            case 'u': {  // SETITEMS
                std::vector<Value*> kv = pop_to_mark();
                set_items(container(Kind::Dict), kv);
                break;
            }
            case 'q': memo_put(take_le(1)); break;                // BINPUT
            case 'r': memo_put(take_le(4)); break;                // LONG_BINPUT
            case 0x94: memo_put(memo_.size()); break;             // MEMOIZE
            case 'h': memo_get(take_le(1)); break;                // BINGET
            case 'j': memo_get(take_le(4)); break;                // LONG_BINGET
            case 'p': memo_put(parse_index(take_line())); break;  // PUT (text)
            case 'g': memo_get(parse_index(take_line())); break;  // GET (text)
            case 'c': {                                           // GLOBAL "module\nname\n"
                std::string module = take_line();
                std::string name = take_line();
                push_global(module, name);
                break;
            }
            case 0x93: {  // STACK_GLOBAL
                Value* name = pop();
                Value* module = pop();
                if (!module->is(Kind::String) || !name->is(Kind::String)) fail("STACK_GLOBAL needs two strings");
                push_global(module->text, name->text);
                break;
            }
            case 'R': {  // REDUCE
                Value* args = pop();
                Value* callable = pop();
                if (!args->is(Kind::Tuple)) fail("REDUCE arguments are not a tuple");
                if (!callable->is(Kind::Global)) fail(std::string("REDUCE on a ") + kind_name(callable->kind));
                push(hooks_.reduce(arena_, callable, args));
                break;
            }
            case 'Q': {  // BINPERSID
                Value* pid = pop();
                push(hooks_.persistent_load(arena_, pid));
                break;
            }
            case 'b': {  // BUILD
                Value* state = pop();
                hooks_.build(top(), state);
                break;
            }
            default: fail("opcode not supported by this reader (only the data opcodes torch.save emits are)");
        }
    }

    uint64_t parse_index(const std::string& s) {
        if (s.empty() || s.size() > 18 || s.find_first_not_of("0123456789") != std::string::npos)
            fail("bad memo index '" + s + "'");
        return std::stoull(s);
    }

    // Each value costs ~160 bytes (with its stack slot); torch.save writes one per ~7 bytes of
    // pickle (names, shapes, strides). At most 2^21 values (~330 MB) or one per 4 bytes, whichever
    // is more, bounds memory at max(~330 MB, 40x the pickle) however the opcodes are chosen (every
    // other structure grows by at most 8 bytes per byte); a real state_dict's pickle is far below
    // both (SNE-RoadSeg's: ~100 KB, ~15000 values).
    static constexpr size_t kBaseValues = size_t(1) << 21;
    static constexpr size_t kBytesPerValue = 4;

    const std::string& in_;
    PickleHooks& hooks_;
    Arena& arena_;
    const std::string& where_;
    size_t pos_;
    size_t op_pos_ = 0;
    unsigned char op_ = 0;
    std::vector<Value*> stack_;
    std::vector<size_t> marks_;
    std::unordered_map<uint64_t, Value*> memo_;
    size_t value_limit_;
};

}  // namespace

Value* read_pickle(const std::string& bytes, PickleHooks& hooks, Arena& arena, const std::string& where) {
    size_t pos = 0;
    return read_pickle(bytes, pos, hooks, arena, where);
}

Value* read_pickle(const std::string& bytes, size_t& pos, PickleHooks& hooks, Arena& arena, const std::string& where) {
    require(pos <= bytes.size(), where + ": pickle starts past the end of the input");
    Machine machine(bytes, pos, hooks, arena, where);
    Value* v = machine.run();
    pos = machine.pos();
    return v;
}

}  // namespace offnet::pickle
