#!/usr/bin/env python3
"""Tests of tools/check-layout: its tokenizer, its function finder and its two rules, on fixture
trees written to a temporary folder (a function of exactly 120 lines passes, one of 121 fails)."""

import importlib.machinery
import importlib.util
import io
import os
import sys
import tempfile
import textwrap
import unittest
from contextlib import redirect_stderr, redirect_stdout

_HERE = os.path.dirname(os.path.abspath(__file__))
_CHECKER = os.path.join(_HERE, "..", "..", "tools", "check-layout")
_loader = importlib.machinery.SourceFileLoader("check_layout", _CHECKER)
_spec = importlib.util.spec_from_loader("check_layout", _loader)
check_layout = importlib.util.module_from_spec(_spec)
_loader.exec_module(check_layout)


def function_of(lines, name="long_one"):
    """C++ text of one function whose body spans `lines` lines, braces included."""
    body = "\n".join(f"  total += {i};" for i in range(lines - 4))
    return (f"int {name}(int total) {{\n  // {{ an opening brace in a comment\n{body}\n"
            "  return total;\n}\n")


def names(source):
    return [(f.name, f.lines) for f in check_layout.functions(source)]


class Tree:
    """A fixture checkout in a temporary folder: files written from a {path: text} map."""

    def __init__(self, files):
        self._dir = tempfile.TemporaryDirectory()
        self.root = self._dir.name
        for path, text in files.items():
            full = os.path.join(self.root, path)
            os.makedirs(os.path.dirname(full), exist_ok=True)
            with open(full, "w", encoding="utf-8") as f:
                f.write(text)

    def run(self):
        """(exit status, stdout, stderr) of the checker's command line on this tree."""
        out, err = io.StringIO(), io.StringIO()
        with redirect_stdout(out), redirect_stderr(err):
            status = check_layout.main(["--root", self.root, "--no-lists"])
        return status, out.getvalue(), err.getvalue()

    def close(self):
        self._dir.cleanup()


class FunctionLength(unittest.TestCase):

    def test_120_lines_pass_and_121_fail(self):
        for lines, expected in ((120, 0), (121, 1)):
            tree = Tree({"src/mod/long.cpp": function_of(lines)})
            try:
                status, _, err = tree.run()
            finally:
                tree.close()
            self.assertEqual(status, expected, err)
            if expected:
                self.assertIn("src/mod/long.cpp:1: long_one is 121 lines (more than 120)", err)

    def test_length_counts_the_braces_lines(self):
        self.assertEqual(names(function_of(120)), [("long_one", 120)])
        self.assertEqual(names("void f() {}\n"), [("f", 1)])
        self.assertEqual(names("void f()\n{\n}\n"), [("f", 2)])

    def test_every_scanned_folder(self):
        for folder in ("src", "drivers", "include", "tools"):
            tree = Tree({f"{folder}/x/long.hpp": function_of(121)})
            try:
                self.assertEqual(tree.run()[0], 1, folder)
            finally:
                tree.close()

    def test_other_folders_are_not_scanned(self):
        tree = Tree({"tests/unit/long.cpp": function_of(500), "src/ok.cpp": function_of(10)})
        try:
            self.assertEqual(tree.run()[0], 0)
        finally:
            tree.close()

    def test_allow_list_and_stale_entries(self):
        tree = Tree({"src/table.cpp": function_of(130, "table")})
        try:
            allowed = {"src/table.cpp:table": "a table"}
            bad, notes, _ = check_layout.check(tree.root, allowed=allowed, being_fixed={})
            self.assertEqual(bad, [])
            self.assertIn("allowed: a table", notes[0])
            bad, _, _ = check_layout.check(tree.root, allowed={"src/gone.cpp:f": "was long"},
                                           being_fixed={"src/table.cpp:table": "elsewhere"})
            self.assertEqual(len(bad), 1)
            self.assertIn("src/gone.cpp:f: listed in check-layout but not", bad[0])
        finally:
            tree.close()


class Scanner(unittest.TestCase):

    def test_braces_in_comments_strings_and_characters(self):
        src = textwrap.dedent(r'''
        // } a comment
        /* { a block
           comment } */
        const char* s = "{ \" }";
        char c = '{';
        char d = '\'';
        const char* r = R"x(a } raw )" string)x";
        const char* u = u8R"(})";
        long n = 1'000'000;
        int f() {
          return '}' + "{"[0];
        }
        ''')
        self.assertEqual(names(src), [("f", 3)])

    def test_preprocessor_lines_are_skipped(self):
        src = "#define OPEN {\n#define MULTI \\\n  }\nint f() { return 1; }\n"
        self.assertEqual(names(src), [("f", 1)])

    def test_namespaces_classes_and_members(self):
        src = textwrap.dedent('''
        namespace a::b {
        namespace {
        struct S : Base {
          int x_{0};
          S() : x_{1}, y_(2) {
          }
         public:
          int get() const noexcept { return x_; }
          auto sum(int a) -> int {
            return a;
          }
          bool operator==(const S& o) const { return x_ == o.x_; }
          S& operator=(const S&) = default;
          int operator()(int v) const { return v; }
          explicit operator bool() const { return true; }
          ~S() {}
        };
        enum class E : int { kA, kB };
        template <typename T, int N = (3 > 2)>
        T twice(T t) {
          return t + t;
        }
        }  // namespace
        int S::outside(int v) const {
          if (v) {
            for (;;) {
            }
          }
          return 0;
        }
        }  // namespace a::b
        extern "C" {
        void c_api() {}
        }
        ''')
        self.assertEqual(names(src), [("S", 2), ("get", 1), ("sum", 3), ("operator==", 1),
                                      ("operator()", 1), ("operator bool", 1), ("~S", 1),
                                      ("twice", 3), ("S::outside", 7), ("c_api", 1)])

    def test_lambda_arguments_in_an_initializer_list(self):
        src = textwrap.dedent('''
            class Source final : public Base {
             public:
              Source(Transport t, Clock c)
                  : t_(std::move(t)),
                    device_(*t_, &now, [this](const Sample& s) { on_sample(s); }),
                    table_{1, 2} {}
              void poll(Sink& sink) override {
                sink_ = &sink;
              }
            };
            extern "C" const char* __lsan_default_suppressions() {
              return "leak:x";
            }
            ''')
        self.assertEqual(names(src), [("<lambda>", 1), ("Source", 1), ("poll", 3),
                                      ("__lsan_default_suppressions", 3)])

    def test_lambdas_count_towards_their_function(self):
        src = textwrap.dedent('''
        int f() {
          auto g = [](int x) {
            return x;
          };
          return g(1);
        }
        const auto kTop = [](int x) mutable -> int {
          return x;
        };
        const Entry kTable[] = {
            {"a", [](Args& a) { return a.n; }},
            {"b", nullptr},
        };
        ''')
        self.assertEqual(names(src), [("f", 6), ("<lambda>", 3), ("<lambda>", 1)])

    def test_initializers_are_not_functions(self):
        src = textwrap.dedent('''
        const std::array<int, 3> kA = {1, 2, 3};
        std::vector<Row> rows{{1, 2}, {3, 4}};
        static Registrar r(Foo{1});
        template <class T>
        concept C = requires(T t) { t.f(); };
        ''')
        self.assertEqual(names(src), [])

    def test_unbalanced_braces_are_an_error(self):
        tree = Tree({"src/bad.cpp": "int f() {\n"})
        try:
            status, _, err = tree.run()
        finally:
            tree.close()
        self.assertEqual(status, 1)
        self.assertIn("src/bad.cpp: cannot scan", err)


class Includes(unittest.TestCase):

    def test_library_including_a_tools_header_fails(self):
        for include in ('"tools/liod-x/helper.hpp"', '"liod-x/helper.hpp"',
                        '"../../tools/liod-x/helper.hpp"'):
            tree = Tree({"tools/liod-x/helper.hpp": "#pragma once\n",
                         "src/mod/a.cpp": f"#include {include}\nint f() {{ return 0; }}\n"})
            try:
                status, _, err = tree.run()
            finally:
                tree.close()
            self.assertEqual(status, 1, include)
            self.assertIn("src/mod/a.cpp:1: includes a tools/ header", err)

    def test_tools_may_include_libraries_and_themselves(self):
        tree = Tree({"tools/liod-x/helper.hpp": '#include "liod/mod/a.hpp"\n',
                     "tools/liod-x/main.cpp": '#include "liod-x/helper.hpp"\n',
                     "include/liod/mod/a.hpp": "#include <vector>\n",
                     "src/mod/a.cpp": '#include "liod/mod/a.hpp"\n'})
        try:
            self.assertEqual(tree.run()[0], 0)
        finally:
            tree.close()


if __name__ == "__main__":
    unittest.main()
