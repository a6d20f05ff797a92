//! Cranelift code for compiled functions ([`crate::jit::FunJit`]): one native function per
//! function and argument kinds, calling each other directly, and the entry the runtime calls.
//! The expressions are [`Gen::emit`]'s, as in a step; what is a function's own is the call
//! protocol ([`Gen::call`]) and the context ([`super::super::fun::Ctx`]) it works on.

use super::{Env, Exit, Gen, Kind, calls_of, kind_of, new_module};
use crate::jit::tree::Tree;
use cranelift_codegen::ir::condcodes::IntCC;
use cranelift_codegen::ir::{self, AbiParam, BlockArg, InstBuilder, MemFlags, UserFuncName, types};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::JITModule;
use cranelift_module::{FuncId, Linkage, Module};
use std::collections::HashMap;

impl Gen<'_> {
    fn ctx(&self) -> ir::Value {
        self.ctx.expect("a function's entry block sets the context parameter")
    }

    /// A value of kind `kind`, for a path whose value nobody reads.
    fn zero(&mut self, kind: Kind) -> ir::Value {
        match kind {
            Kind::Real => self.b.ins().f64const(0.0),
            k => self.b.ins().iconst(k.ty(), 0),
        }
    }

    /// A call of global function `global`, compiled for arguments of the kinds its arguments
    /// have: what [`crate::machine::Machine`]'s `enter` does around a body (the depth limit,
    /// an interrupt, the fuel), in the context's copies, then the callee; a callee that
    /// handed back makes this function hand back too.
    pub(super) fn call(&mut self, global: u32, args: &[Tree], env: &Env, bail: Exit) -> ir::Value {
        let kinds: Vec<Kind> = args.iter().map(|a| kind_of(a, env).unwrap_or(Kind::Int)).collect();
        let ctx = self.ctx();
        let flags = MemFlags::trusted();
        // The closures push the arguments on the value stack: a call that would make it grow
        // goes to them, whose growth the memory budget sees. (Counted before the arguments,
        // which the closures may evaluate with the first ones pushed.)
        let len = self.b.ins().load(types::I64, flags, ctx, CTX_STACK_LEN);
        let longer = self.b.ins().iadd_imm(len, args.len() as i64);
        let cap = self.b.ins().load(types::I64, flags, ctx, CTX_STACK_CAP);
        let grows = self.b.ins().icmp(IntCC::UnsignedGreaterThan, longer, cap);
        self.bail_if(grows, bail);
        self.b.ins().store(flags, longer, ctx, CTX_STACK_LEN);
        let mut vals = vec![ctx];
        for a in args {
            vals.push(self.emit(a, env, bail));
        }
        let result = (env.calls)(global, &kinds).unwrap_or(Kind::Int);
        let Some(&callee) = self.callees.get(&(global, kinds)) else {
            // (`compile_functions` declares every call the body makes, or declines: never
            // here. Should it be, the call is not machine code.)
            self.b.ins().jump(bail.block, &[]);
            let dead = self.b.create_block();
            self.b.switch_to_block(dead);
            return self.zero(result);
        };
        let depth = self.b.ins().load(types::I64, flags, ctx, CTX_DEPTH);
        let max = self.b.ins().load(types::I64, flags, ctx, CTX_MAX_DEPTH);
        let deep = self.b.ins().icmp(IntCC::UnsignedGreaterThanOrEqual, depth, max);
        self.bail_if(deep, bail);
        let flag = self.b.ins().load(types::I64, flags, ctx, CTX_INTERRUPT);
        let interrupted = self.b.ins().atomic_load(types::I8, MemFlags::trusted(), flag);
        self.bail_if(interrupted, bail);
        let fuel = self.b.ins().load(types::I64, flags, ctx, CTX_FUEL);
        let refuel = self.b.create_block();
        let fuelled = self.b.create_block();
        let left = self.b.append_block_param(fuelled, types::I64);
        self.b.ins().brif(fuel, fuelled, &[BlockArg::Value(fuel)], refuel, &[]);
        self.b.switch_to_block(refuel);
        let sig = self.refuel.expect("a function imports the refuelling signature");
        let helper = self.b.ins().iconst(types::I64, crate::jit::fun::refuel as *const () as usize as i64);
        let call = self.b.ins().call_indirect(sig, helper, &[ctx]);
        let failed = self.b.inst_results(call)[0];
        self.bail_if(failed, bail);
        let fuel = self.b.ins().load(types::I64, flags, ctx, CTX_FUEL);
        self.b.ins().jump(fuelled, &[BlockArg::Value(fuel)]);
        self.b.switch_to_block(fuelled);
        let left = self.b.ins().iadd_imm(left, -1);
        self.b.ins().store(flags, left, ctx, CTX_FUEL);
        let deeper = self.b.ins().iadd_imm(depth, 1);
        self.b.ins().store(flags, deeper, ctx, CTX_DEPTH);
        let call = self.b.ins().call(callee, &vals);
        let r = self.b.inst_results(call)[0];
        self.b.ins().store(flags, depth, ctx, CTX_DEPTH);
        self.b.ins().store(flags, len, ctx, CTX_STACK_LEN);
        let bailed = self.b.ins().load(types::I8, flags, ctx, CTX_BAILED);
        self.bail_if(bailed, bail);
        r
    }
}

/// Where [`crate::jit::fun::Ctx`]'s fields sit.
const CTX_FUEL: i32 = std::mem::offset_of!(crate::jit::fun::Ctx, fuel) as i32;
const CTX_DEPTH: i32 = std::mem::offset_of!(crate::jit::fun::Ctx, depth) as i32;
const CTX_MAX_DEPTH: i32 = std::mem::offset_of!(crate::jit::fun::Ctx, max_depth) as i32;
const CTX_INTERRUPT: i32 = std::mem::offset_of!(crate::jit::fun::Ctx, interrupt) as i32;
const CTX_STACK_LEN: i32 = std::mem::offset_of!(crate::jit::fun::Ctx, stack_len) as i32;
const CTX_STACK_CAP: i32 = std::mem::offset_of!(crate::jit::fun::Ctx, stack_cap) as i32;
const CTX_BAILED: i32 = std::mem::offset_of!(crate::jit::fun::Ctx, bailed) as i32;

/// One function to compile: its body, its parameters' kinds and its result's.
pub(in crate::jit) struct FunSpec<'t> {
    pub(in crate::jit) body: &'t Tree,
    pub(in crate::jit) params: Vec<Kind>,
    pub(in crate::jit) result: Kind,
}

/// Compiled functions: the module that owns the code and the address of the entry
/// `fn(ctx, args) -> result`, which calls the first function with its arguments read from
/// `args` (one 64-bit word each: an integer, a real's bits, a boolean in the low byte) and
/// returns its result as such a word.
pub(in crate::jit) struct CompiledFns {
    pub(in crate::jit) module: JITModule,
    pub(in crate::jit) entry: *const u8,
}

/// Compiles `specs` (the first is the one entered) into one module; a call in one of them
/// goes to `index(global, argument kinds)`'s, and `results` gives the kinds calls return.
pub(in crate::jit) fn compile_functions(
    specs: &[FunSpec],
    results: &dyn Fn(u32, &[Kind]) -> Option<Kind>,
    index: &dyn Fn(u32, &[Kind]) -> Option<usize>,
) -> Result<CompiledFns, String> {
    let mut module = new_module()?;
    let ptr = types::I64;
    let sigs: Vec<ir::Signature> = specs
        .iter()
        .map(|f| {
            let mut sig = module.make_signature();
            sig.params.push(AbiParam::new(ptr));
            sig.params.extend(f.params.iter().map(|k| AbiParam::new(k.ty())));
            sig.returns.push(AbiParam::new(f.result.ty()));
            sig
        })
        .collect();
    let mut ids: Vec<FuncId> = Vec::new();
    for (i, sig) in sigs.iter().enumerate() {
        ids.push(module.declare_function(&format!("ccl_fn_{i}"), Linkage::Local, sig).map_err(|e| e.to_string())?);
    }
    let mut refuel_sig = module.make_signature();
    refuel_sig.params.push(AbiParam::new(ptr));
    refuel_sig.returns.push(AbiParam::new(types::I8));
    let mut ctx = module.make_context();
    let mut fctx = FunctionBuilderContext::new();
    for (i, spec) in specs.iter().enumerate() {
        ctx.func.signature = sigs[i].clone();
        ctx.func.name = UserFuncName::user(0, ids[i].as_u32());
        let env = Env { cells: &Vec::new(), lists: &Vec::new(), params: &spec.params, calls: results };
        let mut calls = Vec::new();
        calls_of(spec.body, &env, &mut calls);
        let mut callees = HashMap::new();
        for (g, kinds) in calls {
            let j = index(g, &kinds).ok_or("a call of a function not compiled")?;
            let f = module.declare_func_in_func(ids[j], &mut ctx.func);
            callees.insert((g, kinds), f);
        }
        let refuel = ctx.func.import_signature(refuel_sig.clone());
        {
            let b = FunctionBuilder::new(&mut ctx.func, &mut fctx);
            let mut g = Gen::new(b);
            g.callees = callees;
            g.refuel = Some(refuel);
            let entry = g.b.create_block();
            g.b.append_block_params_for_function_params(entry);
            g.b.switch_to_block(entry);
            let params = g.b.block_params(entry).to_vec();
            g.ctx = Some(params[0]);
            g.params = params[1..].to_vec();
            // Handing back: the context says so; the caller ignores the value.
            let exit = g.b.create_block();
            let body = g.b.create_block();
            g.b.ins().jump(body, &[]);
            g.b.switch_to_block(exit);
            let one = g.b.ins().iconst(types::I8, 1);
            g.b.ins().store(MemFlags::trusted(), one, params[0], CTX_BAILED);
            let zero = g.zero(spec.result);
            g.b.ins().return_(&[zero]);
            g.b.switch_to_block(body);
            let v = g.emit(spec.body, &env, Exit { block: exit });
            g.b.ins().return_(&[v]);
            g.b.seal_all_blocks();
            g.b.finalize();
        }
        module.define_function(ids[i], &mut ctx).map_err(|e| format!("{e:?}"))?;
        module.clear_context(&mut ctx);
    }
    // The entry: `fn(ctx, args) -> word`.
    let mut sig = module.make_signature();
    sig.params.push(AbiParam::new(ptr));
    sig.params.push(AbiParam::new(ptr));
    sig.returns.push(AbiParam::new(types::I64));
    let entry = module.declare_function("ccl_fn_entry", Linkage::Local, &sig).map_err(|e| e.to_string())?;
    ctx.func.signature = sig;
    ctx.func.name = UserFuncName::user(0, entry.as_u32());
    let first = specs.first().ok_or("no function")?;
    let callee = module.declare_func_in_func(ids[0], &mut ctx.func);
    {
        let mut b = FunctionBuilder::new(&mut ctx.func, &mut fctx);
        let block = b.create_block();
        b.append_block_params_for_function_params(block);
        b.switch_to_block(block);
        let params = b.block_params(block).to_vec();
        let mut vals = vec![params[0]];
        for (i, k) in first.params.iter().enumerate() {
            vals.push(b.ins().load(k.ty(), MemFlags::trusted(), params[1], (i * 8) as i32));
        }
        let call = b.ins().call(callee, &vals);
        let r = b.inst_results(call)[0];
        let word = match first.result {
            Kind::Int => r,
            Kind::Real => b.ins().bitcast(types::I64, MemFlags::new(), r),
            Kind::Bool => b.ins().uextend(types::I64, r),
        };
        b.ins().return_(&[word]);
        b.seal_all_blocks();
        b.finalize();
    }
    module.define_function(entry, &mut ctx).map_err(|e| format!("{e:?}"))?;
    module.clear_context(&mut ctx);
    module.finalize_definitions().map_err(|e| e.to_string())?;
    let entry = module.get_finalized_function(entry);
    Ok(CompiledFns { module, entry })
}
