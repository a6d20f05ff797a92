-- Starts `ccl lsp` for CCL buffers in Neovim 0.7 and later (Vim reads only the `.vim` files of
-- this directory, so it ignores this one). See editors/README.md. Settings, all optional:
--   vim.g.ccl_lsp = false                           -- no server (syntax colours only)
--   vim.g.ccl_lsp_cmd = { "/path/to/ccl", "lsp" }   -- the command (default: ccl on PATH)
--   vim.g.ccl_include_path = { "/path/to/libs" }    -- like `ccl -I DIR`
if vim.g.loaded_ccl_lsp then
  return
end
vim.g.loaded_ccl_lsp = true

-- The nearest directory above `file` holding `.git`, or the file's own directory: one server
-- per project.
local function root_of(file)
  local dir = vim.fn.fnamemodify(file, ":p:h")
  local git = vim.fn.finddir(".git", dir .. ";")
  if git == "" then
    return dir
  end
  return vim.fn.fnamemodify(git, ":p:h:h")
end

-- Neovim 0.7 has no `vim.lsp.start`: its clients are started and shared per root here.
local clients_by_root = {}
local warned = false

local function start(buf)
  if vim.g.ccl_lsp == false or vim.g.ccl_lsp == 0 then
    return
  end
  local cmd = vim.g.ccl_lsp_cmd or { "ccl", "lsp" }
  if vim.fn.executable(cmd[1]) ~= 1 then
    if not warned then
      warned = true
      vim.notify("ccl: `" .. cmd[1] .. "` is not executable; set vim.g.ccl_lsp_cmd (editors/README.md)",
        vim.log.levels.WARN)
    end
    return
  end
  local config = {
    name = "ccl",
    cmd = cmd,
    root_dir = root_of(vim.api.nvim_buf_get_name(buf)),
    init_options = { includePath = vim.g.ccl_include_path or {} },
  }
  if vim.lsp.start then -- 0.8 and later, 0.11 included
    vim.api.nvim_buf_call(buf, function()
      vim.lsp.start(config)
    end)
    return
  end
  local id = clients_by_root[config.root_dir]
  if id == nil or vim.lsp.client_is_stopped(id) then
    id = vim.lsp.start_client(config)
    clients_by_root[config.root_dir] = id
  end
  if id then
    vim.lsp.buf_attach_client(buf, id)
  end
end

vim.api.nvim_create_autocmd("FileType", {
  group = vim.api.nvim_create_augroup("ccl_lsp", { clear = true }),
  pattern = "ccl",
  callback = function(args)
    vim.bo[args.buf].commentstring = "// %s"
    start(args.buf)
  end,
})
