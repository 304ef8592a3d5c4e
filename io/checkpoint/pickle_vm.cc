#include "io/checkpoint/pickle_vm.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <iomanip>
#include <limits>
#include <sstream>

#include "io/base/check.h"

namespace igev::ckpt::internal {
namespace {

// Every pickle opcode of protocols 0-5 by its byte, so that rejected ones are reported by name.
const char* OpcodeName(uint8_t op) {
  switch (op) {
    case '(': return "MARK";
    case '.': return "STOP";
    case '0': return "POP";
    case '1': return "POP_MARK";
    case '2': return "DUP";
    case 'F': return "FLOAT";
    case 'I': return "INT";
    case 'J': return "BININT";
    case 'K': return "BININT1";
    case 'L': return "LONG";
    case 'M': return "BININT2";
    case 'N': return "NONE";
    case 'P': return "PERSID";
    case 'Q': return "BINPERSID";
    case 'R': return "REDUCE";
    case 'S': return "STRING";
    case 'T': return "BINSTRING";
    case 'U': return "SHORT_BINSTRING";
    case 'V': return "UNICODE";
    case 'X': return "BINUNICODE";
    case 'a': return "APPEND";
    case 'b': return "BUILD";
    case 'c': return "GLOBAL";
    case 'd': return "DICT";
    case '}': return "EMPTY_DICT";
    case 'e': return "APPENDS";
    case 'g': return "GET";
    case 'h': return "BINGET";
    case 'i': return "INST";
    case 'j': return "LONG_BINGET";
    case 'l': return "LIST";
    case ']': return "EMPTY_LIST";
    case 'o': return "OBJ";
    case 'p': return "PUT";
    case 'q': return "BINPUT";
    case 'r': return "LONG_BINPUT";
    case 's': return "SETITEM";
    case 't': return "TUPLE";
    case ')': return "EMPTY_TUPLE";
    case 'u': return "SETITEMS";
    case 'G': return "BINFLOAT";
    case 0x80: return "PROTO";
    case 0x81: return "NEWOBJ";
    case 0x82: return "EXT1";
    case 0x83: return "EXT2";
    case 0x84: return "EXT4";
    case 0x85: return "TUPLE1";
    case 0x86: return "TUPLE2";
    case 0x87: return "TUPLE3";
    case 0x88: return "NEWTRUE";
    case 0x89: return "NEWFALSE";
    case 0x8a: return "LONG1";
    case 0x8b: return "LONG4";
    case 'B': return "BINBYTES";
    case 'C': return "SHORT_BINBYTES";
    case 0x8c: return "SHORT_BINUNICODE";
    case 0x8d: return "BINUNICODE8";
    case 0x8e: return "BINBYTES8";
    case 0x8f: return "EMPTY_SET";
    case 0x90: return "ADDITEMS";
    case 0x91: return "FROZENSET";
    case 0x92: return "NEWOBJ_EX";
    case 0x93: return "STACK_GLOBAL";
    case 0x94: return "MEMOIZE";
    case 0x95: return "FRAME";
    case 0x96: return "BYTEARRAY8";
    case 0x97: return "NEXT_BUFFER";
    case 0x98: return "READONLY_BUFFER";
    default: return nullptr;
  }
}

std::string DescribeOpcode(uint8_t op) {
  std::ostringstream s;
  const char* name = OpcodeName(op);
  s << (name ? name : "") << (name ? " " : "") << "(0x" << std::hex << std::setw(2) << std::setfill('0')
    << static_cast<int>(op) << ")";
  return s.str();
}

bool StorageDtype(const std::string& global, ScalarType* dtype) {
  static const std::pair<const char*, ScalarType> kTypes[] = {
      {"torch.FloatStorage", ScalarType::kFloat32}, {"torch.DoubleStorage", ScalarType::kFloat64},
      {"torch.HalfStorage", ScalarType::kFloat16},  {"torch.BFloat16Storage", ScalarType::kBFloat16},
      {"torch.LongStorage", ScalarType::kInt64},    {"torch.IntStorage", ScalarType::kInt32},
      {"torch.ShortStorage", ScalarType::kInt16},   {"torch.CharStorage", ScalarType::kInt8},
      {"torch.ByteStorage", ScalarType::kUInt8},    {"torch.BoolStorage", ScalarType::kBool},
  };
  for (const auto& [name, type] : kTypes) {
    if (global == name) {
      *dtype = type;
      return true;
    }
  }
  return false;
}

}  // namespace

const char* ValueKindName(ValueKind kind) {
  switch (kind) {
    case ValueKind::kNone: return "None";
    case ValueKind::kBool: return "bool";
    case ValueKind::kInt: return "int";
    case ValueKind::kFloat: return "float";
    case ValueKind::kString: return "str";
    case ValueKind::kBytes: return "bytes";
    case ValueKind::kTuple: return "tuple";
    case ValueKind::kList: return "list";
    case ValueKind::kDict: return "dict";
    case ValueKind::kGlobal: return "global";
    case ValueKind::kStorage: return "storage";
    case ValueKind::kTensor: return "tensor";
    case ValueKind::kOpaque: return "object";
  }
  return "?";
}

const Value* Value::Get(const std::string& key) const {
  if (kind != ValueKind::kDict) return nullptr;
  auto it = dict_index.find(key);
  return it == dict_index.end() ? nullptr : dict[it->second].second;
}

bool Value::IsStringKeyedDict() const {
  if (kind != ValueKind::kDict) return false;
  for (const auto& kv : dict) {
    if (kv.first->kind != ValueKind::kString) return false;
  }
  return true;
}

Unpickler::Unpickler(std::string source, std::string pickle_name, StorageLoader loader)
    : source_(std::move(source)), pickle_name_(std::move(pickle_name)), loader_(std::move(loader)) {}

Value* Unpickler::New(ValueKind kind) {
  arena_.push_back(std::make_unique<Value>());
  arena_.back()->kind = kind;
  return arena_.back().get();
}

#define PICKLE_ERROR(offset) THROW_DATA_ERROR(source_) << pickle_name_ << " offset " << (offset) << ": "

const Value* Unpickler::Load(const uint8_t* data, size_t size) {
  std::vector<Value*> stack;
  std::vector<size_t> marks;  // stack heights at each MARK
  std::unordered_map<uint64_t, Value*> memo;
  size_t pos = 0;
  size_t op_pos = 0;

  auto need = [&](uint64_t n) {
    if (n > size - pos) {
      PICKLE_ERROR(op_pos) << DescribeOpcode(data[op_pos]) << " needs " << n << " bytes, only " << (size - pos)
                           << " left (truncated pickle)";
    }
  };
  auto read_uint = [&](int n) -> uint64_t {
    need(n);
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<uint64_t>(data[pos + i]) << (8 * i);
    pos += n;
    return v;
  };
  auto read_line = [&]() -> std::string {
    const void* nl = std::memchr(data + pos, '\n', size - pos);
    if (!nl) PICKLE_ERROR(op_pos) << DescribeOpcode(data[op_pos]) << ": unterminated text argument";
    const size_t len = static_cast<const uint8_t*>(nl) - (data + pos);
    std::string s(reinterpret_cast<const char*>(data + pos), len);
    pos += len + 1;
    return s;
  };
  auto pop = [&]() -> Value* {
    if (stack.empty() || (!marks.empty() && stack.size() <= marks.back())) {
      PICKLE_ERROR(op_pos) << DescribeOpcode(data[op_pos]) << " on an empty stack";
    }
    Value* v = stack.back();
    stack.pop_back();
    return v;
  };
  auto top = [&]() -> Value* {
    if (stack.empty() || (!marks.empty() && stack.size() <= marks.back())) {
      PICKLE_ERROR(op_pos) << DescribeOpcode(data[op_pos]) << " on an empty stack";
    }
    return stack.back();
  };
  // Pops everything above the last MARK, and the mark.
  auto pop_mark = [&]() -> std::vector<Value*> {
    if (marks.empty()) PICKLE_ERROR(op_pos) << DescribeOpcode(data[op_pos]) << " without a MARK";
    std::vector<Value*> items(stack.begin() + static_cast<std::ptrdiff_t>(marks.back()), stack.end());
    stack.resize(marks.back());
    marks.pop_back();
    return items;
  };
  auto make_string = [&](ValueKind kind, uint64_t len) {
    need(len);
    Value* v = New(kind);
    v->text.assign(reinterpret_cast<const char*>(data + pos), static_cast<size_t>(len));
    pos += static_cast<size_t>(len);
    stack.push_back(v);
  };
  auto make_int = [&](int64_t x) {
    Value* v = New(ValueKind::kInt);
    v->int_value = x;
    stack.push_back(v);
  };
  auto make_tuple = [&](std::vector<Value*> items) {
    Value* v = New(ValueKind::kTuple);
    v->items = std::move(items);
    stack.push_back(v);
  };
  auto set_item = [&](Value* dict, Value* key, Value* value) {
    if (dict->kind != ValueKind::kDict) {
      PICKLE_ERROR(op_pos) << DescribeOpcode(data[op_pos]) << " on a " << ValueKindName(dict->kind)
                           << (dict->kind == ValueKind::kOpaque ? " (" + dict->text + ")" : "") << ", not a dict";
    }
    if (key->kind == ValueKind::kString) {
      auto [it, inserted] = dict->dict_index.emplace(key->text, dict->dict.size());
      if (!inserted) {
        dict->dict[it->second].second = value;
        return;
      }
    }
    dict->dict.emplace_back(key, value);
  };
  auto append = [&](Value* list, Value* item) {
    if (list->kind != ValueKind::kList) {
      PICKLE_ERROR(op_pos) << DescribeOpcode(data[op_pos]) << " on a " << ValueKindName(list->kind)
                           << ", not a list";
    }
    list->items.push_back(item);
  };
  auto memo_get = [&](uint64_t index) {
    auto it = memo.find(index);
    if (it == memo.end()) PICKLE_ERROR(op_pos) << DescribeOpcode(data[op_pos]) << ": memo " << index << " is unset";
    stack.push_back(it->second);
  };
  auto make_global = [&](const std::string& module, const std::string& name) {
    Value* v = New(ValueKind::kGlobal);
    v->text = module + "." + name;
    stack.push_back(v);
  };

  while (true) {
    if (pos >= size) PICKLE_ERROR(pos) << "pickle ends without STOP (truncated)";
    op_pos = pos;
    const uint8_t op = data[pos++];
    switch (op) {
      case 0x80: {  // PROTO
        const uint64_t proto = read_uint(1);
        if (proto < 2 || proto > 5) PICKLE_ERROR(op_pos) << "unsupported pickle protocol " << proto;
        break;
      }
      case 0x95: read_uint(8); break;  // FRAME: a length hint only
      case '.': {                       // STOP
        Value* result = pop();
        return result;
      }
      case '(': marks.push_back(stack.size()); break;
      case '0': pop(); break;
      case '1': pop_mark(); break;
      case '2': stack.push_back(top()); break;
      case 'N': stack.push_back(New(ValueKind::kNone)); break;
      case 0x88:
      case 0x89: {
        Value* v = New(ValueKind::kBool);
        v->int_value = op == 0x88 ? 1 : 0;
        stack.push_back(v);
        break;
      }
      case 'K': make_int(static_cast<int64_t>(read_uint(1))); break;
      case 'M': make_int(static_cast<int64_t>(read_uint(2))); break;
      case 'J': make_int(static_cast<int32_t>(static_cast<uint32_t>(read_uint(4)))); break;
      case 0x8a:
      case 0x8b: {  // LONG1 / LONG4: little-endian two's complement of n bytes
        const uint64_t n = read_uint(op == 0x8a ? 1 : 4);
        need(n);
        if (n > 8) PICKLE_ERROR(op_pos) << DescribeOpcode(op) << ": integer of " << n << " bytes exceeds int64";
        uint64_t v = 0;
        for (uint64_t i = 0; i < n; ++i) v |= static_cast<uint64_t>(data[pos + i]) << (8 * i);
        if (n > 0 && n < 8 && (data[pos + n - 1] & 0x80)) v |= ~uint64_t{0} << (8 * n);  // sign-extend
        pos += static_cast<size_t>(n);
        make_int(static_cast<int64_t>(v));
        break;
      }
      case 'I': {  // INT (protocol 0 text): "01"/"00" are True/False
        const std::string s = read_line();
        if (s == "01" || s == "00") {
          Value* v = New(ValueKind::kBool);
          v->int_value = s == "01";
          stack.push_back(v);
          break;
        }
        char* end = nullptr;
        errno = 0;
        const long long x = std::strtoll(s.c_str(), &end, 10);
        if (s.empty() || *end != '\0' || errno != 0) PICKLE_ERROR(op_pos) << "INT: bad integer '" << s << "'";
        make_int(x);
        break;
      }
      case 'G': {  // BINFLOAT: big-endian IEEE double
        need(8);
        uint64_t bits = 0;
        for (int i = 0; i < 8; ++i) bits = (bits << 8) | data[pos + i];
        pos += 8;
        Value* v = New(ValueKind::kFloat);
        std::memcpy(&v->float_value, &bits, 8);
        stack.push_back(v);
        break;
      }
      case 'X': make_string(ValueKind::kString, read_uint(4)); break;
      case 0x8c: make_string(ValueKind::kString, read_uint(1)); break;
      case 0x8d: make_string(ValueKind::kString, read_uint(8)); break;
      case 'T': make_string(ValueKind::kString, read_uint(4)); break;  // BINSTRING (py2 str)
      case 'U': make_string(ValueKind::kString, read_uint(1)); break;
      case 'B': make_string(ValueKind::kBytes, read_uint(4)); break;
      case 'C': make_string(ValueKind::kBytes, read_uint(1)); break;
      case 0x8e: make_string(ValueKind::kBytes, read_uint(8)); break;
      case '}': stack.push_back(New(ValueKind::kDict)); break;
      case ']': stack.push_back(New(ValueKind::kList)); break;
      case 0x8f: stack.push_back(New(ValueKind::kList)); break;  // EMPTY_SET: kept as a list
      case ')': make_tuple({}); break;
      case 't': make_tuple(pop_mark()); break;
      case 0x85: {
        Value* a = pop();
        make_tuple({a});
        break;
      }
      case 0x86: {
        Value* b = pop();
        Value* a = pop();
        make_tuple({a, b});
        break;
      }
      case 0x87: {
        Value* c = pop();
        Value* b = pop();
        Value* a = pop();
        make_tuple({a, b, c});
        break;
      }
      case 'l':
      case 0x91: {  // LIST, FROZENSET
        Value* v = New(ValueKind::kList);
        v->items = pop_mark();
        stack.push_back(v);
        break;
      }
      case 'd': {
        std::vector<Value*> items = pop_mark();
        if (items.size() % 2 != 0) PICKLE_ERROR(op_pos) << "DICT with an odd number of items";
        Value* v = New(ValueKind::kDict);
        for (size_t i = 0; i < items.size(); i += 2) set_item(v, items[i], items[i + 1]);
        stack.push_back(v);
        break;
      }
      case 'a': {
        Value* item = pop();
        append(top(), item);
        break;
      }
      case 'e':
      case 0x90: {  // APPENDS, ADDITEMS
        std::vector<Value*> items = pop_mark();
        Value* list = top();
        for (Value* item : items) append(list, item);
        break;
      }
      case 's': {
        Value* value = pop();
        Value* key = pop();
        set_item(top(), key, value);
        break;
      }
      case 'u': {
        std::vector<Value*> items = pop_mark();
        if (items.size() % 2 != 0) PICKLE_ERROR(op_pos) << "SETITEMS with an odd number of items";
        Value* dict = top();
        for (size_t i = 0; i < items.size(); i += 2) set_item(dict, items[i], items[i + 1]);
        break;
      }
      case 'q': memo[read_uint(1)] = top(); break;
      case 'r': memo[read_uint(4)] = top(); break;
      case 0x94: {
        const uint64_t index = memo.size();
        memo[index] = top();
        break;
      }
      case 'p': {
        const std::string s = read_line();
        char* end = nullptr;
        const unsigned long long index = std::strtoull(s.c_str(), &end, 10);
        if (s.empty() || *end != '\0') PICKLE_ERROR(op_pos) << "PUT: bad memo index '" << s << "'";
        memo[index] = top();
        break;
      }
      case 'h': memo_get(read_uint(1)); break;
      case 'j': memo_get(read_uint(4)); break;
      case 'g': {
        const std::string s = read_line();
        char* end = nullptr;
        const unsigned long long index = std::strtoull(s.c_str(), &end, 10);
        if (s.empty() || *end != '\0') PICKLE_ERROR(op_pos) << "GET: bad memo index '" << s << "'";
        memo_get(index);
        break;
      }
      case 'c': {
        const std::string module = read_line();
        const std::string name = read_line();
        make_global(module, name);
        break;
      }
      case 0x93: {  // STACK_GLOBAL
        Value* name = pop();
        Value* module = pop();
        if (module->kind != ValueKind::kString || name->kind != ValueKind::kString) {
          PICKLE_ERROR(op_pos) << "STACK_GLOBAL needs two strings";
        }
        make_global(module->text, name->text);
        break;
      }
      case 'R': {
        Value* args = pop();
        Value* callable = pop();
        stack.push_back(Call(callable, args, op_pos));
        break;
      }
      case 0x81: {  // NEWOBJ cls args -> an object we do not model
        pop();
        Value* cls = pop();
        Value* v = New(ValueKind::kOpaque);
        v->text = cls->kind == ValueKind::kGlobal ? cls->text : ValueKindName(cls->kind);
        stack.push_back(v);
        break;
      }
      case 0x92: {  // NEWOBJ_EX cls args kwargs
        pop();
        pop();
        Value* cls = pop();
        Value* v = New(ValueKind::kOpaque);
        v->text = cls->kind == ValueKind::kGlobal ? cls->text : ValueKindName(cls->kind);
        stack.push_back(v);
        break;
      }
      case 'b': {  // BUILD: the state (e.g. the state dict's _metadata) is not needed: drop it
        pop();
        top();
        break;
      }
      case 'Q': {
        Value* pid = pop();
        stack.push_back(PersistentLoad(pid, op_pos));
        break;
      }
      default:
        PICKLE_ERROR(op_pos) << (OpcodeName(op) ? "unsupported" : "unknown") << " pickle opcode "
                             << DescribeOpcode(op);
    }
  }
}

Value* Unpickler::Call(Value* callable, Value* args, size_t op_offset) {
  if (callable->kind != ValueKind::kGlobal) {
    PICKLE_ERROR(op_offset) << "REDUCE of a " << ValueKindName(callable->kind) << ", not a GLOBAL";
  }
  if (args->kind != ValueKind::kTuple) {
    PICKLE_ERROR(op_offset) << "REDUCE of " << callable->text << " with " << ValueKindName(args->kind)
                            << " arguments, not a tuple";
  }
  const std::string& name = callable->text;
  if (name == "collections.OrderedDict") {
    Value* dict = New(ValueKind::kDict);
    // OrderedDict() or OrderedDict([(key, value), ...]).
    if (!args->items.empty() && args->items[0]->kind == ValueKind::kList) {
      for (Value* pair : args->items[0]->items) {
        if (pair->kind != ValueKind::kTuple || pair->items.size() != 2) {
          PICKLE_ERROR(op_offset) << "OrderedDict argument is not a list of pairs";
        }
        Value* key = pair->items[0];
        if (key->kind == ValueKind::kString && dict->dict_index.count(key->text)) {
          dict->dict[dict->dict_index[key->text]].second = pair->items[1];
          continue;
        }
        if (key->kind == ValueKind::kString) dict->dict_index[key->text] = dict->dict.size();
        dict->dict.emplace_back(key, pair->items[1]);
      }
    }
    return dict;
  }
  if (name == "torch._utils._rebuild_tensor_v2" || name == "torch._utils._rebuild_tensor") {
    return RebuildTensor(args, op_offset);
  }
  if (name == "torch._utils._rebuild_parameter" || name == "torch._utils._rebuild_parameter_with_state") {
    if (args->items.empty() || args->items[0]->kind != ValueKind::kTensor) {
      PICKLE_ERROR(op_offset) << name << " without a tensor argument";
    }
    return args->items[0];
  }
  // Anything else (e.g. numpy scalars, argparse Namespaces in a training checkpoint) becomes an opaque
  // value: harmless unless a tensor is needed from it.
  Value* v = New(ValueKind::kOpaque);
  v->text = name;
  return v;
}

Value* Unpickler::PersistentLoad(Value* pid, size_t op_offset) {
  if (pid->kind != ValueKind::kTuple || pid->items.size() != 5 || pid->items[0]->kind != ValueKind::kString ||
      pid->items[0]->text != "storage") {
    PICKLE_ERROR(op_offset) << "BINPERSID: expected ('storage', type, key, location, numel)";
  }
  const Value* type = pid->items[1];
  const Value* key = pid->items[2];
  const Value* numel = pid->items[4];
  if (type->kind != ValueKind::kGlobal) PICKLE_ERROR(op_offset) << "BINPERSID: storage type is not a GLOBAL";
  ScalarType dtype;
  if (!StorageDtype(type->text, &dtype)) {
    PICKLE_ERROR(op_offset) << "unsupported storage type GLOBAL " << type->text;
  }
  if (key->kind != ValueKind::kString) PICKLE_ERROR(op_offset) << "BINPERSID: storage key is not a string";
  if (numel->kind != ValueKind::kInt || numel->int_value < 0) {
    PICKLE_ERROR(op_offset) << "BINPERSID: bad element count for storage " << key->text;
  }
  auto it = storages_.find(key->text);
  if (it == storages_.end()) {
    auto storage = std::make_shared<Storage>();
    storage->dtype = dtype;
    storage->key = key->text;
    storage->numel = numel->int_value;
    storage->bytes = loader_(key->text, dtype, numel->int_value);
    it = storages_.emplace(key->text, std::move(storage)).first;
  } else if (it->second->dtype != dtype || it->second->numel != numel->int_value) {
    PICKLE_ERROR(op_offset) << "storage " << key->text << " referenced with two different types or sizes";
  }
  Value* v = New(ValueKind::kStorage);
  v->storage = it->second;
  return v;
}

Value* Unpickler::RebuildTensor(Value* args, size_t op_offset) {
  const auto& a = args->items;
  if (!a.empty() && a[0]->kind == ValueKind::kOpaque) {
    PICKLE_ERROR(op_offset) << "tensor storage built by the unsupported GLOBAL " << a[0]->text;
  }
  if (a.size() < 4 || a[0]->kind != ValueKind::kStorage || a[1]->kind != ValueKind::kInt ||
      a[2]->kind != ValueKind::kTuple || a[3]->kind != ValueKind::kTuple) {
    PICKLE_ERROR(op_offset) << "_rebuild_tensor arguments are not (storage, offset, size, stride, ...)";
  }
  const Storage& storage = *a[0]->storage;
  Value* v = New(ValueKind::kTensor);
  TensorRecord& t = v->tensor;
  t.dtype = storage.dtype;
  t.storage_key = storage.key;
  t.storage = storage.bytes;
  t.storage_offset = a[1]->int_value;
  const auto& size = a[2]->items;
  const auto& stride = a[3]->items;
  if (size.size() != stride.size()) {
    PICKLE_ERROR(op_offset) << "tensor on storage " << storage.key << " has " << size.size() << " sizes but "
                            << stride.size() << " strides";
  }
  constexpr int64_t kMax = std::numeric_limits<int64_t>::max() / 2;
  int64_t numel = 1;
  int64_t last = t.storage_offset;  // highest element index the view touches
  for (size_t d = 0; d < size.size(); ++d) {
    if (size[d]->kind != ValueKind::kInt || stride[d]->kind != ValueKind::kInt || size[d]->int_value < 0 ||
        stride[d]->int_value < 0) {
      PICKLE_ERROR(op_offset) << "tensor on storage " << storage.key << ": bad size or stride in dimension " << d;
    }
    const int64_t s = size[d]->int_value;
    const int64_t st = stride[d]->int_value;
    t.sizes.push_back(s);
    t.strides.push_back(st);
    if (s != 0 && numel > kMax / s) PICKLE_ERROR(op_offset) << "tensor size overflows";
    numel *= s;
    if (s > 0 && st > 0 && (s - 1) > (kMax - last) / st) PICKLE_ERROR(op_offset) << "tensor extent overflows";
    if (s > 0) last += (s - 1) * st;
  }
  if (t.storage_offset < 0 || (numel > 0 && last >= storage.numel)) {
    PICKLE_ERROR(op_offset) << "tensor view (offset " << t.storage_offset << ", last element " << last
                            << ") lies outside storage " << storage.key << " of " << storage.numel << " elements";
  }
  return v;
}

#undef PICKLE_ERROR

}  // namespace igev::ckpt::internal
