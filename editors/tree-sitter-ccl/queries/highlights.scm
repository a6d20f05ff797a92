; Highlights for CCL, with Helix's capture names (other editors fall back along the dots:
; `constant.numeric.integer` is a `constant` where no `constant.numeric` is themed).
;
; No node gets two captures: an identifier is captured by its position (declared name,
; parameter, called function, field, variable use) and never by a catch-all `(identifier)`
; pattern. Helix before 25.07 let the first matching pattern win, Helix since then, Neovim and
; the tree-sitter CLI let the last one win; with no overlap the order does not matter (a test
; of the Rust crate checks this over every .ccl file of the repository).

(comment) @comment

; ------------------------------------------------------------------------------ literals

(integer) @constant.numeric.integer
(real) @constant.numeric.float
(boolean) @constant.builtin.boolean
(string) @string
(escape_sequence) @constant.character.escape
(file_name) @string.special.path

; --------------------------------------------------------------------------------- types

(primitive_type) @type.builtin
"list" @type.builtin
(type_variable) @type.parameter
[
  (varargs)
  (open_row)
] @punctuation.special

; ------------------------------------------------------------------------------ keywords

"include" @keyword.control.import

[
  "fun"
  "lambda"
  "\\"
  "program"
] @keyword.function

"external" @keyword.storage.modifier

[
  "if"
  "then"
  "else"
] @keyword.control.conditional

[
  "let"
  "in"
  "end"
  "sharing"
  "compose"
  "needs"
] @keyword

[
  "head"
  "tail"
] @keyword.operator

; ----------------------------------------------------------------------------- operators

[
  "&"
  "|"
  "<>"
  "<"
  "<="
  ">"
  ">="
  "="
  "!="
  "+"
  "-"
  "<<"
  "*"
  "/"
  "%"
  "#"
  "@"
  "^"
  "!"
  "'"
  ":="
  "->"
] @operator

[
  "("
  ")"
  "{"
  "}"
  "["
  "]"
] @punctuation.bracket

[
  ","
  ";"
  "."
  ":"
] @punctuation.delimiter

; --------------------------------------------------------------------------------- names

; Functions: declared, external, called with parentheses or applied by juxtaposition.
(function_declaration
  name: (identifier) @function)
(external_declaration
  name: (identifier) @function)
(call
  function: (identifier) @function)
(application
  function: (identifier) @function)

; Programs (the language server's semantic tokens also call them namespaces).
(program_declaration
  name: (identifier) @namespace)
(program_instance
  program: (identifier) @namespace)
(compose
  program: (identifier) @namespace)

; Parameters and bound names: of functions, lambdas, programs, `let` and `compose`.
(function_parameters
  (identifier) @variable.parameter)
(lambda
  parameter: (identifier) @variable.parameter)
(program_parameters
  (identifier) @variable.parameter)
(binding
  name: (identifier) @variable.parameter)
(compose
  variable: (identifier) @variable.parameter)

; Record fields.
(field_initializer
  name: (identifier) @variable.other.member)
(field_access
  field: (identifier) @variable.other.member)
(field_type
  name: (identifier) @variable.other.member)

; Every other identifier is a variable: one used in an expression, assigned, shared or
; needed.
[
  (source_file
    (identifier) @variable)
  (atomic_program
    (identifier) @variable)
  (command_block
    (identifier) @variable)
  (assignment
    (identifier) @variable)
  (binary_expression
    (identifier) @variable)
  (unary_expression
    (identifier) @variable)
  (previous
    (identifier) @variable)
  (application
    argument: (identifier) @variable)
  (field_access
    record: (identifier) @variable)
  (index_expression
    (identifier) @variable)
  (arguments
    (identifier) @variable)
  (list
    (identifier) @variable)
  (parenthesized_expression
    (identifier) @variable)
  (lambda
    body: (identifier) @variable)
  (function_declaration
    body: (identifier) @variable)
  (let_expression
    body: (identifier) @variable)
  (binding
    value: (identifier) @variable)
  (if_expression
    (identifier) @variable)
  (field_initializer
    value: (identifier) @variable)
  (guarded_command
    guard: (identifier) @variable)
  (compose
    list: (identifier) @variable)
  (sharing_group
    (identifier) @variable)
  (sharing
    (identifier) @variable)
  (needs
    (identifier) @variable)
]
