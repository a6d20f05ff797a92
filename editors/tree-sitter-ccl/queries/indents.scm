; Indentation (Helix): the inside of brackets, `let`, `if` and a composition continued over
; several lines is indented one level; closing brackets and `in`, `else`, `end` at the start
; of a line go back.

[
  (atomic_program)
  (command_block)
  (list)
  (record)
  (record_type)
  (arguments)
  (external_parameters)
  (program_parameters)
  (parenthesized_expression)
  (parenthesized_program)
  (let_expression)
  (if_expression)
  (program_sum)
  (sharing_group)
] @indent

[
  "}"
  "]"
  ")"
  "in"
  "else"
  "end"
] @outdent
