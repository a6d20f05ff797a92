// The CCL extension: starts `ccl lsp` and connects it to VS Code.
'use strict';

const vscode = require('vscode');
const { LanguageClient, TransportKind } = require('vscode-languageclient/node');

let client;

function makeClient() {
  const config = vscode.workspace.getConfiguration('ccl');
  const command = config.get('server.path') || 'ccl';
  const run = { command, args: ['lsp'], transport: TransportKind.stdio };
  const serverOptions = { run, debug: run };
  const clientOptions = {
    documentSelector: [
      { scheme: 'file', language: 'ccl' },
      { scheme: 'untitled', language: 'ccl' }
    ],
    initializationOptions: { includePath: config.get('includePath') || [] }
  };
  return new LanguageClient('ccl', 'CCL Language Server', serverOptions, clientOptions);
}

function activate(context) {
  client = makeClient();
  client.start();
  context.subscriptions.push(
    vscode.commands.registerCommand('ccl.restartServer', async () => {
      if (client) {
        await client.stop();
      }
      client = makeClient();
      await client.start();
    })
  );
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
