" Vim syntax file for CCL, the guarded-command language (Vim, and Neovim without the LSP).
" Language: CCL (docs/language.md)
" Install:  copy or link editors/vim into a 'runtimepath' directory (editors/README.md).
" The keyword list is the lexer's (lang/src/syntax/lexer.rs, KEYWORDS); a test keeps them equal.

if exists("b:current_syntax")
  finish
endif

syn keyword cclInclude      include nextgroup=cclIncludeName skipwhite
syn match   cclIncludeName  contained "\S\+"
syn keyword cclConditional  if then else end
syn keyword cclKeyword      let in lambda head tail
syn keyword cclStorage      fun external program
syn keyword cclProgram      sharing compose needs
syn keyword cclType         unit bool int real string list
syn keyword cclBoolean      true false
" `'x`: the previous value of x (in an external declaration, a type variable).
syn match   cclPrimed       "'[A-Za-z_][A-Za-z0-9_]*"
syn match   cclNumber       "\<[0-9]\+\>"
syn match   cclFloat        "\<[0-9]*\.[0-9]\+\([eE][+-]\=[0-9]\+\)\=\>"
syn match   cclFloat        "\.[0-9]\+\([eE][+-]\=[0-9]\+\)\=\>"
syn region  cclString       start=+"+ skip=+\\\\\|\\"+ end=+"+ contains=cclEscape
syn match   cclEscape       contained +\\[abfnrtv\\"]+
syn match   cclOperator     ":=\|->\|<<\|<=\|>=\|!=\|[-+*/%^@#&|!<>=\\]"
" After the operators, so that it wins where both match: `<>` joins strings.
syn match   cclConcat       "<>"
syn keyword cclTodo         contained TODO FIXME XXX NOTE
syn region  cclComment      start="/\*" end="\*/" contains=cclTodo
syn match   cclComment      "//.*$" contains=cclTodo
syn match   cclFunction     "\(\<\(fun\|program\)\s\+\)\@<=[A-Za-z_][A-Za-z0-9_]*"

hi def link cclInclude      Include
hi def link cclIncludeName  String
hi def link cclConditional  Conditional
hi def link cclKeyword      Keyword
hi def link cclStorage      StorageClass
hi def link cclProgram      Keyword
hi def link cclType         Type
hi def link cclPrimed       Special
hi def link cclBoolean      Boolean
hi def link cclNumber       Number
hi def link cclFloat        Float
hi def link cclString       String
hi def link cclEscape       SpecialChar
hi def link cclConcat       Operator
hi def link cclOperator     Operator
hi def link cclTodo         Todo
hi def link cclComment      Comment
hi def link cclFunction     Function

let b:current_syntax = "ccl"
