" CCL programs and GRS structure files (editors/README.md).
autocmd BufRead,BufNewFile *.ccl setfiletype ccl
