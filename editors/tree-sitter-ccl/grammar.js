/**
 * @file A tree-sitter grammar for CCL, the guarded-command Computation and Control Language.
 * @license MIT
 *
 * It follows the language reference (shared/spec/ccl-language.md) and the project's own pest
 * grammar (lang/src/syntax/grammar.pest), plus our extensions (docs/language.md, "Extensions
 * of ours": the top-level `sharing NAME := a, b, c` group).
 *
 * It is written for editors, so it is more permissive than `ccl check` where being exact would
 * only cost rules: the placement rules of prefix operators (`2 ^ -1`, `a + lambda x . x`, which
 * ccl refuses) are not enforced, though every program ccl accepts gets the tree its precedence
 * table gives. Type errors, naturally, are not syntax errors here either.
 */

/// <reference types="tree-sitter-cli/dsl" />
// @ts-check

// Precedences, as the binding powers of ccl's Pratt parser (lang/src/syntax/pratt.rs): an
// infix operator of level k binds with power 10k; a prefix operator is given the power its
// operand is parsed with, so that `prec.left` makes it take exactly the infix operators that
// bind tighter (`! a + b` is `!(a + b)`, `! a < b` is `(!a) < b`, `- 1 @ L` is `-(1 @ L)`,
// `- 2 ^ 2` is `-(2 ^ 2)`, `head L + 1` is `(head L) + 1`).
const PREC = {
  lambda: 0,
  or: 10, // & | <>
  compare: 20, // < <= > >= = !=
  not: 29,
  add: 30, // + - <<
  neg: 39, // prefix - and '
  mul: 40, // * / % # @
  head: 49, // prefix head, tail
  pow: 50, // ^
  call: 70, // `f(x)` rather than `f (x)` as an application: ccl parses both as a call
};

// The keywords, as `KEYWORDS` in lang/src/syntax/lexer.rs (a test of the Rust crate checks
// that they agree). They are reserved: never an identifier, even where no keyword fits, so
// that `p() + q() sharing x` at top level is an error, not an application of `sharing`.
const KEYWORDS = [
  'include', 'lambda', 'true', 'false', 'let', 'in', 'if', 'then', 'else', 'end', 'fun', 'head',
  'tail', 'external', 'program', 'sharing', 'compose', 'needs', 'unit', 'bool', 'int', 'real',
  'string', 'list',
];

/** `rule` repeated at least once, separated by `sep`. */
function sepBy1(sep, rule) {
  return seq(rule, repeat(seq(sep, rule)));
}

/** `rule` repeated, separated by `sep` (possibly none). */
function sepBy(sep, rule) {
  return optional(sepBy1(sep, rule));
}

module.exports = grammar({
  name: 'ccl',

  extras: $ => [/[ \t\r\n]/, $.comment],

  word: $ => $.identifier,

  reserved: {
    global: _ => KEYWORDS,
  },

  supertypes: $ => [$._expression, $._program, $._type],

  rules: {
    // A file is a sequence of top-level statements separated by `;` (empty statements
    // allowed, the last `;` optional); `include` takes no `;` (the `;` would be part of the
    // file name).
    source_file: $ => seq(
      repeat(choice(';', $.include, seq($._statement, ';'))),
      optional($._statement),
    ),

    _statement: $ => choice(
      $.function_declaration,
      $.external_declaration,
      $.program_declaration,
      $.sharing_group,
      $.assignment,
      $._expression,
    ),

    // `include NAME`: the name is the maximal run of non-white characters (spec 1.1).
    include: $ => seq('include', field('path', $.file_name)),
    file_name: _ => /[^ \t\r\n]+/,

    // `fun f x y . e`
    function_declaration: $ => seq(
      'fun',
      field('name', $.identifier),
      field('parameters', $.function_parameters),
      '.',
      field('body', $._expression),
    ),
    function_parameters: $ => repeat1($.identifier),

    // `external T name ( T1, ..., Tn ) "lib" "symbol"`
    external_declaration: $ => seq(
      'external',
      field('type', $._type),
      field('name', $.identifier),
      field('parameters', $.external_parameters),
      field('library', $.string),
      field('symbol', $.string),
    ),
    external_parameters: $ => seq('(', sepBy(',', choice($._type, $.varargs)), ')'),
    varargs: _ => '...',

    // `sharing NAME := a, b, c` (ours): a named group of shared variables.
    sharing_group: $ => seq(
      'sharing',
      field('name', $.identifier),
      ':=',
      sepBy1(',', field('member', $.identifier)),
    ),

    // `x := e`, `L[i] := e`, `r.f := e`: at top level, as a program's initializer and as a
    // command of a guarded command.
    assignment: $ => seq(field('left', $._expression), ':=', field('right', $._expression)),

    // ------------------------------------------------------------------------------ types

    _type: $ => choice(
      $.function_type,
      $.list_type,
      $.primitive_type,
      $.type_variable,
      $.record_type,
      $.parenthesized_type,
    ),
    _type_operand: $ => choice(
      $.list_type,
      $.primitive_type,
      $.type_variable,
      $.record_type,
      $.parenthesized_type,
    ),
    function_type: $ => prec.right(seq(
      field('parameter', $._type_operand),
      '->',
      field('result', $._type),
    )),
    list_type: $ => seq(field('element', $._type_operand), 'list'),
    primitive_type: _ => choice('unit', 'bool', 'int', 'real', 'string'),
    type_variable: _ => /'[A-Za-z_][A-Za-z0-9_]*/,
    parenthesized_type: $ => seq('(', $._type, ')'),
    // `[ f := T, ... ]`; a trailing `...` makes the record open.
    record_type: $ => seq(
      '[',
      optional(choice(
        $.open_row,
        seq(sepBy1(',', $.field_type), optional(seq(',', $.open_row))),
      )),
      ']',
    ),
    field_type: $ => seq(field('name', $.identifier), ':=', field('type', $._type)),
    open_row: _ => '...',

    // --------------------------------------------------------------------------- programs

    // `program p ( a, b ) := PROG`
    program_declaration: $ => seq(
      'program',
      field('name', $.identifier),
      field('parameters', $.program_parameters),
      ':=',
      field('body', $._program),
    ),
    program_parameters: $ => seq('(', sepBy(',', $.identifier), ')'),

    _program: $ => choice(
      $.program_sum,
      $.compose,
      $._program_operand,
    ),
    _program_operand: $ => choice(
      $.atomic_program,
      $.program_instance,
      $.parenthesized_program,
    ),
    // `p(...) + q(...) sharing x, y`: left-nested, each sharing list belongs to its own `+`.
    program_sum: $ => seq(
      field('left', $._program),
      '+',
      field('right', $._program_operand),
      optional(field('sharing', $.sharing)),
    ),
    // `compose i in L : p(e1, ..., en) sharing v`
    compose: $ => seq(
      'compose',
      field('variable', $.identifier),
      'in',
      field('list', $._expression),
      ':',
      field('program', $.identifier),
      field('arguments', $.arguments),
      optional(field('sharing', $.sharing)),
    ),
    sharing: $ => seq('sharing', sepBy(',', $.identifier)),
    program_instance: $ => seq(field('program', $.identifier), field('arguments', $.arguments)),
    parenthesized_program: $ => seq('(', $._program, ')'),

    // `{ stat ... }`: initializers end with `;` (the last one may omit it), guarded commands
    // with `}` and an optional `;`.
    atomic_program: $ => seq(
      '{',
      repeat(choice(
        $.needs,
        $.guarded_command,
        seq($._initializer, ';'),
      )),
      optional($._initializer),
      '}',
    ),
    _initializer: $ => choice($.assignment, $._expression),
    needs: $ => seq('needs', sepBy1(',', $.identifier), ';'),
    // `guard : { c1, c2; c3 }`: commands separated by `,` or `;`, a trailing one allowed.
    guarded_command: $ => seq(
      field('guard', $._expression),
      ':',
      field('body', $.command_block),
      optional(';'),
    ),
    command_block: $ => seq(
      '{',
      sepBy1(choice(',', ';'), $._command),
      optional(choice(',', ';')),
      '}',
    ),
    _command: $ => choice($.assignment, $._expression),

    // ------------------------------------------------------------------------ expressions

    _expression: $ => choice(
      $.lambda,
      $.binary_expression,
      $.unary_expression,
      $.previous,
      $._postfix,
    ),

    // `lambda x . e`, `\ x . e`: the body extends as far right as possible.
    lambda: $ => prec.left(PREC.lambda, seq(
      choice('lambda', '\\'),
      field('parameter', $.identifier),
      '.',
      field('body', $._expression),
    )),

    binary_expression: $ => {
      const table = [
        [PREC.or, choice('&', '|', '<>')],
        [PREC.compare, choice('<', '<=', '>', '>=', '=', '!=')],
        [PREC.add, choice('+', '-', '<<')],
        [PREC.mul, choice('*', '/', '%', '#', '@')],
        [PREC.pow, '^'],
      ];
      return choice(...table.map(([p, op]) => prec.left(p, seq(
        field('left', $._expression),
        // @ts-ignore: the table mixes strings and choices
        field('operator', op),
        field('right', $._expression),
      ))));
    },

    unary_expression: $ => choice(
      prec.left(PREC.not, seq(field('operator', '!'), field('operand', $._expression))),
      prec.left(PREC.neg, seq(field('operator', '-'), field('operand', $._expression))),
      prec.left(PREC.head, seq(
        field('operator', choice('head', 'tail')),
        field('operand', $._expression),
      )),
    ),

    // `'x`: the value `x` had before its last assignment (spec 5.2).
    previous: $ => prec.left(PREC.neg, seq("'", field('operand', $._expression))),

    // Level 6: application by juxtaposition, field access, indexing, calls. An argument of an
    // application is an atom: `f -1` is a subtraction, `f r.x` is `(f r).x`.
    _postfix: $ => choice(
      $.application,
      $.field_access,
      $.index_expression,
      $.call,
      $._atom,
    ),
    application: $ => seq(field('function', $._postfix), field('argument', $._atom)),
    field_access: $ => seq(field('record', $._postfix), '.', field('field', $.identifier)),
    index_expression: $ => seq(field('list', $._postfix), '[', field('index', $._expression), ']'),
    // `name(a, b)`: a native call, or `f(x)` for a lambda.
    call: $ => prec(PREC.call, seq(field('function', $.identifier), field('arguments', $.arguments))),
    arguments: $ => seq('(', sepBy(',', $._expression), ')'),

    // Level 7.
    _atom: $ => choice(
      $.identifier,
      $.integer,
      $.real,
      $.string,
      $.boolean,
      $.let_expression,
      $.if_expression,
      $.parenthesized_expression,
      $.list,
      $.record,
    ),
    parenthesized_expression: $ => seq('(', $._expression, ')'),
    list: $ => seq('{', sepBy(',', $._expression), '}'),
    record: $ => seq('[', sepBy(',', $.field_initializer), ']'),
    field_initializer: $ => seq(field('name', $.identifier), ':=', field('value', $._expression)),
    // `let x := e, y := e2 in body end`: the bindings are sequential.
    let_expression: $ => seq(
      'let',
      sepBy1(',', $.binding),
      'in',
      field('body', $._expression),
      'end',
    ),
    binding: $ => seq(field('name', $.identifier), ':=', field('value', $._expression)),
    if_expression: $ => seq(
      'if',
      field('condition', $._expression),
      'then',
      field('consequence', $._expression),
      'else',
      field('alternative', $._expression),
      'end',
    ),

    // ---------------------------------------------------------------------------- lexical

    identifier: _ => /[A-Za-z_][A-Za-z0-9_]*/,
    integer: _ => /[0-9]+/,
    // `1.0`, `.5`, `3.1415927E-2`, `1.5e3`; `1.` is not a real.
    real: _ => /[0-9]*\.[0-9]+([eE][+-]?[0-9]+)?/,
    boolean: _ => choice('true', 'false'),

    // Strings may span lines. The escapes are `\a \b \f \n \r \t \v \\ \"` and
    // backslash-newline (a line continuation); any other backslash pair stays as written, so
    // it is part of the text.
    string: $ => seq(
      '"',
      repeat(choice($.string_content, $.escape_sequence)),
      token.immediate('"'),
    ),
    // prec(1): inside a string, `//` and `/*` are text, not the start of a comment.
    string_content: _ => token.immediate(prec(1, /([^"\\]|\\[^abfnrtv\\"\r\n])+/)),
    escape_sequence: _ => token.immediate(/\\([abfnrtv\\"]|\r?\n)/),

    // `// ...` to the end of the line, `/* ... */` (not nested).
    comment: _ => token(choice(
      seq('//', /[^\n]*/),
      seq('/*', /[^*]*\*+([^/*][^*]*\*+)*/, '/'),
    )),
  },
});
