; Scopes and local names, so that an editor that reads them (Helix) colours each use of a
; parameter or bound name as its definition is coloured.

[
  (function_declaration)
  (lambda)
  (let_expression)
  (program_declaration)
  (compose)
] @local.scope

(function_parameters
  (identifier) @local.definition.variable.parameter)
(lambda
  parameter: (identifier) @local.definition.variable.parameter)
(program_parameters
  (identifier) @local.definition.variable.parameter)
(binding
  name: (identifier) @local.definition.variable.parameter)
(compose
  variable: (identifier) @local.definition.variable.parameter)

; References: identifiers used as expressions, not field names (`r.x` is not a use of a
; parameter `x`) nor declared names.
[
  (source_file
    (identifier) @local.reference)
  (atomic_program
    (identifier) @local.reference)
  (command_block
    (identifier) @local.reference)
  (assignment
    (identifier) @local.reference)
  (binary_expression
    (identifier) @local.reference)
  (unary_expression
    (identifier) @local.reference)
  (previous
    (identifier) @local.reference)
  (application
    (identifier) @local.reference)
  (call
    function: (identifier) @local.reference)
  (field_access
    record: (identifier) @local.reference)
  (index_expression
    (identifier) @local.reference)
  (arguments
    (identifier) @local.reference)
  (list
    (identifier) @local.reference)
  (parenthesized_expression
    (identifier) @local.reference)
  (lambda
    body: (identifier) @local.reference)
  (function_declaration
    body: (identifier) @local.reference)
  (let_expression
    body: (identifier) @local.reference)
  (binding
    value: (identifier) @local.reference)
  (if_expression
    (identifier) @local.reference)
  (field_initializer
    value: (identifier) @local.reference)
  (guarded_command
    guard: (identifier) @local.reference)
  (compose
    list: (identifier) @local.reference)
]
